locoman_add_module(core SOURCES core/error.cpp core/strings.cpp)

locoman_add_module(model
  SOURCES model/robot_model.cpp model/robot_dynamics.cpp model/home_posture.cpp model/urdf_check.cpp
          model/step_envelope.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen
  PRIVATE_DEPS dart dart-utils-urdf NLopt::nlopt PkgConfig::TINYXML2)


# Ipopt 3.11 (Debian): pkg-config only; its headers need HAVE_CSTDDEF defined before inclusion.
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET GLOBAL ipopt)
find_library(LOCOMAN_LDL_LIBRARY ldl REQUIRED)
find_library(LOCOMAN_AMD_LIBRARY amd REQUIRED)
find_library(LOCOMAN_SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_path(LOCOMAN_SUITESPARSE_INCLUDE_DIR ldl.h PATH_SUFFIXES suitesparse REQUIRED)

locoman_add_module(qp
  SOURCES qp/problem.cpp qp/builder.cpp qp/ipm_solver.cpp qp/qps_reader.cpp qp/ipopt_solver.cpp qp/nlopt_solver.cpp
          qp/active_set_solver.cpp qp/solver_registry.cpp qp/sparse_ldl.cpp
          qp/nlp.cpp qp/nlp_ipopt.cpp qp/nlp_nlopt.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen
  PRIVATE_DEPS ${LOCOMAN_AMD_LIBRARY} ${LOCOMAN_SUITESPARSECONFIG_LIBRARY}
               PkgConfig::IPOPT NLopt::nlopt)
target_include_directories(locoman_qp PRIVATE ${LOCOMAN_SUITESPARSE_INCLUDE_DIR})
target_compile_definitions(locoman_qp PRIVATE HAVE_CSTDDEF)

locoman_add_module(gait
  SOURCES gait/stability.cpp gait/footstep_planner.cpp gait/swing.cpp gait/gait_generator.cpp
  PUBLIC_DEPS locoman::qp)

locoman_add_module(wbc
  SOURCES wbc/whole_body_controller.cpp wbc/task.cpp wbc/task_registry.cpp wbc/tasks/task_support.cpp
          wbc/tasks/com_task.cpp wbc/tasks/pose_task.cpp wbc/tasks/position_task.cpp wbc/tasks/orientation_task.cpp
          wbc/tasks/height_task.cpp wbc/tasks/posture_task.cpp wbc/tasks/relative_position_task.cpp
          wbc/tasks/joint_task.cpp
  PUBLIC_DEPS locoman::model locoman::qp)

locoman_add_module(stabilizer
  SOURCES stabilizer/support_polygon.cpp stabilizer/com_stabilizer.cpp
  PUBLIC_DEPS locoman::qp)

# Retargeting consumes mocap::HumanSample (include/locoman/mocap/human_motion.hpp, header-only for it).
locoman_add_module(retarget
  SOURCES retarget/joint_map.cpp retarget/retargeter.cpp
  PUBLIC_DEPS locoman::model)

locoman_add_module(mocap
  SOURCES mocap/recording.cpp mocap/any_recording.cpp mocap/mvnx_reader.cpp mocap/bvh_reader.cpp mocap/mxtp.cpp mocap/mxtp_network.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::TINYXML2)

# The multi-mode runtime: the modes, the state machine and the blend of the task references (no DART, no sockets,
# no YAML).
locoman_add_module(control
  SOURCES control/settings.cpp control/task_references.cpp control/standing_mode.cpp control/walking_mode.cpp
          control/low_level_mode.cpp control/playback_mode.cpp control/runtime.cpp
  PUBLIC_DEPS locoman::model locoman::gait locoman::wbc locoman::retarget locoman::stabilizer locoman::trajectory)

# Sensing and estimation: simulated encoders, IMU and F/T sensors, the floating-base EKF (no DART).
locoman_add_module(estimation
  SOURCES estimation/sensors.cpp estimation/estimator.cpp
  PUBLIC_DEPS locoman::model)

locoman_add_module(sim
  SOURCES sim/simulator.cpp sim/closed_loop.cpp sim/loop.cpp sim/walking.cpp sim/retargeting.cpp sim/replay.cpp
          sim/faults.cpp
  PUBLIC_DEPS locoman::model locoman::gait locoman::wbc locoman::retarget locoman::stabilizer locoman::mocap
              locoman::control locoman::estimation
  PRIVATE_DEPS dart)

# Pre-optimised trajectories: the file format, its splines and the online player (no DART, Ipopt or NLopt).
locoman_add_module(trajectory
  SOURCES trajectory/trajectory.cpp trajectory/spline.cpp trajectory/player.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen)

# Offline whole-body trajectory optimisation (collocation NLP, Ipopt through the qp module's NLP layer).
find_package(OpenSSL REQUIRED)
locoman_add_module(offline
  SOURCES offline/motion.cpp offline/plan.cpp offline/collocation.cpp offline/optimiser.cpp
  PUBLIC_DEPS locoman::model locoman::qp locoman::trajectory
  PRIVATE_DEPS locoman::wbc dart OpenSSL::Crypto)

# The independent checker of trajectory files: no optimiser code (DART dynamics and FCL, the qp module's solver).
locoman_add_module(verify
  SOURCES verify/trajectory_checker.cpp
  PUBLIC_DEPS locoman::model locoman::trajectory
  PRIVATE_DEPS locoman::qp dart PkgConfig::TINYXML2 OpenSSL::Crypto)

# ---- calibration: the operator's limb-length ratios (Ceres 2.1) ----
find_package(Ceres 2.1 REQUIRED)
add_custom_target(locoman_build_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${PROJECT_BINARY_DIR}/generated/locoman_build_commit.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/BuildCommit.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/locoman_build_commit.hpp)
locoman_add_module(calibration
  SOURCES calibration/segment_lengths.cpp calibration/calibration.cpp calibration/stage_r_problem.cpp
          calibration/mvn_skeleton.cpp calibration/synthetic.cpp calibration/operator_file.cpp
          calibration/build_info.cpp
  PUBLIC_DEPS locoman::retarget locoman::mocap
  PRIVATE_DEPS Ceres::ceres)
add_dependencies(locoman_calibration locoman_build_commit)
target_include_directories(locoman_calibration PRIVATE ${PROJECT_BINARY_DIR}/generated)

locoman_add_module(io
  SOURCES io/yaml_reader.cpp io/robot_config.cpp io/gait_config.cpp io/retarget_config.cpp io/controller_config.cpp
          io/gamepad_config.cpp io/motion_config.cpp io/operator_file.cpp io/calibration_config.cpp
          io/commands.cpp
  PUBLIC_DEPS locoman::model locoman::gait locoman::retarget locoman::wbc locoman::input locoman::offline
              locoman::calibration
  PRIVATE_DEPS yaml-cpp)

# ---- input: operator input devices (gamepad mapping, SDL2 game controller, scripted timeline). No DART, no sim. ----
find_package(SDL2 REQUIRED CONFIG)
locoman_add_module(input
  SOURCES input/event_spec.cpp input/gamepad_mapping.cpp input/timeline.cpp input/sdl_gamepad.cpp
  PUBLIC_DEPS locoman::core Eigen3::Eigen
  PRIVATE_DEPS SDL2::SDL2)

# Closed-loop experiment configurations: the simulator's settings, `sim walk`, `sim retarget` and `run` (io reads the
# online stack's configurations and does not depend on the simulator; this module does).
locoman_add_module(experiment
  SOURCES experiment/sim_settings_reader.cpp experiment/mode_readers.cpp experiment/walk_config.cpp experiment/retarget_sim_config.cpp
          experiment/run_config.cpp experiment/run.cpp
  PUBLIC_DEPS locoman::io locoman::sim locoman::control locoman::input locoman::mocap
  PRIVATE_DEPS yaml-cpp)

add_subdirectory(apps)

# ---- sweep: parameter sweeps of locoman jobs (specification, case folders, local and Slurm runners) ----
locoman_add_module(sweep
  SOURCES sweep/jobs.cpp sweep/spec.cpp sweep/runner.cpp
  PUBLIC_DEPS locoman::core
  PRIVATE_DEPS locoman::io locoman::experiment yaml-cpp OpenSSL::Crypto)

# ---- console: the operator's web console (Boost.Beast HTTP + WebSocket server, nlohmann-json; the page under
# web/console/). Beast is compiled in server.cpp only.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)
locoman_add_module(console
  SOURCES console/scene.cpp console/publisher.cpp console/messages.cpp console/server.cpp console/console.cpp
  PUBLIC_DEPS locoman::model locoman::control locoman::sim
  PRIVATE_DEPS locoman::input Boost::system nlohmann_json::nlohmann_json PkgConfig::TINYXML2 Threads::Threads)
target_compile_definitions(locoman_console PRIVATE LOCOMAN_CONSOLE_WEB_ROOT="${PROJECT_SOURCE_DIR}/web/console")
