find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test helpers (malloc counting, data paths).
add_library(locoman_testing STATIC support/alloc_counter.cpp support/test_paths.cpp)
target_include_directories(locoman_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(locoman_testing PUBLIC GTest::gtest)
target_compile_definitions(locoman_testing PRIVATE LOCOMAN_TESTING_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   LOCOMAN_TESTING_BINARY_DIR="${PROJECT_BINARY_DIR}")

# Every unit and rt test executable (the sanitiser preset builds only these: issue 20).
add_custom_target(locoman_unit_rt_tests)

# locoman_add_test(NAME LABEL SOURCES... LIBS ...)
function(locoman_add_test name label)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE locoman_testing GTest::gtest_main ${ARG_LIBS})
  locoman_set_warnings(${name})
  if(LOCOMAN_SANITIZE_SUBSET_ONLY AND NOT name IN_LIST LOCOMAN_SANITIZE_SUBSET)
    return()  # the target exists (others refer to it) but is neither registered nor built by the test targets
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                       DISCOVERY_TIMEOUT 60)
  if(label STREQUAL "unit" OR label STREQUAL "rt")
    add_dependencies(locoman_unit_rt_tests ${name})
  endif()
endfunction()

locoman_add_test(core_test unit SOURCES unit/core/error_test.cpp LIBS locoman::core)
locoman_add_test(model_test unit
  SOURCES unit/model/robot_model_test.cpp unit/model/jacobian_test.cpp unit/model/dynamics_test.cpp
          unit/model/bad_urdf_test.cpp unit/model/home_posture_test.cpp unit/model/step_envelope_test.cpp
  LIBS locoman::model locoman::io dart dart-utils-urdf)
locoman_add_test(io_test unit SOURCES unit/io/robot_config_test.cpp unit/io/walk_config_test.cpp LIBS locoman::io locoman::experiment)
locoman_add_test(rt_test rt SOURCES rt/kinematics_alloc_test.cpp LIBS locoman::io locoman::model)

# The command line, end to end.
add_test(NAME cli.end_to_end COMMAND ${CMAKE_COMMAND} -DLOCOMAN=$<TARGET_FILE:locoman>
         -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cli_work
         -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.cmake)
set_tests_properties(cli.end_to_end PROPERTIES LABELS integration)

string(JOIN " " consumer_flags ${LOCOMAN_SANITIZER_FLAGS})
# Packaging: install to a temporary prefix, then configure, build and run an outside consumer project.
add_test(NAME packaging.consumer COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR}
         -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/packaging
         -DGENERATOR=${CMAKE_GENERATOR} "-DCONSUMER_FLAGS=${consumer_flags}"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/consumer_test.cmake)
set_tests_properties(packaging.consumer PROPERTIES LABELS integration TIMEOUT 600)

# ---- qp module ----
locoman_add_test(qp_ipm_test unit SOURCES unit/qp/ipm_test.cpp LIBS locoman::qp)
locoman_add_test(qp_builder_test unit SOURCES unit/qp/builder_test.cpp LIBS locoman::qp)
locoman_add_test(qp_agreement_test unit SOURCES unit/qp/solvers_agreement_test.cpp LIBS locoman::qp)
target_include_directories(qp_agreement_test PRIVATE ${PROJECT_SOURCE_DIR}/benchmarks)
locoman_add_test(qp_reference_test unit SOURCES unit/qp/reference_solvers_test.cpp LIBS locoman::qp)
locoman_add_test(qp_qps_test unit SOURCES unit/qp/qps_reader_test.cpp LIBS locoman::qp)
locoman_add_test(qp_active_set_test unit SOURCES unit/qp/active_set_test.cpp LIBS locoman::qp)
locoman_add_test(qp_sparse_ldl_test unit SOURCES unit/qp/sparse_ldl_test.cpp LIBS locoman::qp)

# ---- gait module ----
locoman_add_test(gait_test unit SOURCES unit/gait/stability_test.cpp unit/gait/footstep_planner_test.cpp
                 unit/gait/gait_generator_test.cpp
                 LIBS locoman::gait)

# ---- gait, end to end through the command line ----
locoman_add_test(gait_files_test integration SOURCES integration/gait_files_test.cpp LIBS)
target_compile_definitions(gait_files_test PRIVATE LOCOMAN_CLI="$<TARGET_FILE:locoman>")
add_dependencies(gait_files_test locoman)
add_test(NAME notebooks.execute COMMAND ${CMAKE_COMMAND} -DLOCOMAN=$<TARGET_FILE:locoman> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/notebooks -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/notebook_test.cmake)
# The timeouts guard against a hang only (24 s here; a host 4x slower and busy must pass).
set_tests_properties(notebooks.execute PROPERTIES LABELS integration TIMEOUT 900)

# ---- wbc module ----
locoman_add_test(wbc_test unit SOURCES unit/wbc/whole_body_controller_test.cpp unit/wbc/task_test.cpp
                 LIBS locoman::wbc locoman::io locoman::experiment)

# ---- sim module ----
locoman_add_test(sim_test unit SOURCES unit/sim/simulator_test.cpp LIBS locoman::sim locoman::io locoman::experiment)
locoman_add_test(walking_sim_test integration SOURCES integration/walking_sim_test.cpp LIBS locoman::sim locoman::io locoman::experiment)

# ---- stabilizer module ----
locoman_add_test(stabilizer_test unit SOURCES unit/stabilizer/support_polygon_test.cpp
                 unit/stabilizer/com_stabilizer_test.cpp LIBS locoman::stabilizer)

# ---- retarget module (and its YAML reader in io) ----
locoman_add_test(retarget_test unit SOURCES unit/retarget/joint_map_test.cpp unit/retarget/retargeter_test.cpp
                 unit/retarget/recordings_test.cpp unit/retarget/retarget_config_test.cpp
                 LIBS locoman::retarget locoman::io locoman::experiment)

# ---- mocap module ----
locoman_add_test(mocap_test unit
  SOURCES unit/mocap/recording_test.cpp unit/mocap/mvnx_test.cpp unit/mocap/bvh_test.cpp unit/mocap/mxtp_test.cpp
          unit/mocap/network_test.cpp
  LIBS locoman::mocap)

# ---- the low-level mode in closed loop (retargeting + stabiliser + controller + DART), and its command line ----
foreach(part 1 2)
  locoman_add_test(retarget_recordings_${part}_test integration SOURCES integration/retarget_recordings_test.cpp
                   LIBS locoman::sim locoman::io locoman::experiment)
  target_compile_definitions(retarget_recordings_${part}_test PRIVATE LOCOMAN_RECORDINGS_PART=${part})
endforeach()
locoman_add_test(retarget_sim_test integration SOURCES integration/retarget_sim_test.cpp LIBS locoman::sim locoman::io locoman::experiment)
locoman_add_test(retarget_cli_test integration SOURCES integration/retarget_cli_test.cpp LIBS locoman::mocap)
target_compile_definitions(retarget_cli_test PRIVATE LOCOMAN_CLI="$<TARGET_FILE:locoman>")
add_dependencies(retarget_cli_test locoman)
locoman_add_test(retarget_sim_config_test unit SOURCES unit/io/retarget_sim_config_test.cpp LIBS locoman::io locoman::experiment)

# ---- the multi-mode runtime: the paper's experiment ----
# ---- input module (gamepad mapping, scripted timeline, SDL2 game controller) and its YAML reader in io ----
locoman_add_test(input_test unit SOURCES unit/input/gamepad_mapping_test.cpp unit/input/timeline_test.cpp
                 unit/input/gamepad_config_test.cpp LIBS locoman::input locoman::io locoman::experiment)
find_package(SDL2 REQUIRED CONFIG)  # the test drives SDL's virtual joystick itself
locoman_add_test(sdl_gamepad_test integration SOURCES integration/sdl_gamepad_test.cpp
                 LIBS locoman::input locoman::io SDL2::SDL2)
add_test(NAME cli.gamepad COMMAND ${CMAKE_COMMAND} -DLOCOMAN=$<TARGET_FILE:locoman> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/gamepad_cli_work -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/gamepad_cli_test.cmake)
set_tests_properties(cli.gamepad PROPERTIES LABELS integration)

# ---- NLP description layer (qp module) and the offline trajectory optimisation ----
locoman_add_test(qp_nlp_test unit SOURCES unit/qp/nlp_test.cpp LIBS locoman::qp)
locoman_add_test(offline_test unit SOURCES unit/offline/collocation_test.cpp unit/offline/motion_spec_test.cpp
                 LIBS locoman::offline locoman::io)
# The trajectory library (file format, splines, player): linked alone, it needs neither DART nor Ipopt nor NLopt.
locoman_add_test(trajectory_test unit SOURCES unit/trajectory/trajectory_test.cpp LIBS locoman::trajectory)
locoman_add_test(trajectory_rt_test rt SOURCES rt/player_alloc_test.cpp LIBS locoman::trajectory)
# The committed trajectories: not stale, converged, passing the independent checker (and its control cases).
locoman_add_test(trajectories_test integration SOURCES integration/trajectories_test.cpp
                 LIBS locoman::verify locoman::offline locoman::io)
locoman_add_test(offline_cli_test integration SOURCES integration/offline_cli_test.cpp LIBS)
target_compile_definitions(offline_cli_test PRIVATE LOCOMAN_CLI="$<TARGET_FILE:locoman>")
add_dependencies(offline_cli_test locoman)
# The player's references through the shared whole-body controller, kinematically (no DART).
locoman_add_test(player_replay_test integration SOURCES integration/player_replay_test.cpp
                 LIBS locoman::trajectory locoman::wbc locoman::experiment)
locoman_add_test(runtime_test integration SOURCES integration/runtime_test.cpp LIBS locoman::experiment)
locoman_add_test(multi_mode_sim_test integration SOURCES integration/multi_mode_sim_test.cpp
                 LIBS locoman::experiment locoman::input locoman::io SDL2::SDL2)

# ---- calibration module (limb-length ratios, Ceres) ----
# The Monte Carlo: one test (the 100 seeds drawn once) on two threads, so it takes both processors; no time budget.
add_executable(calibration_monte_carlo_test unit/calibration/monte_carlo_test.cpp)
target_include_directories(calibration_monte_carlo_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(calibration_monte_carlo_test PRIVATE locoman_testing GTest::gtest_main locoman::calibration
                      locoman::io locoman::mocap)
locoman_set_warnings(calibration_monte_carlo_test)
add_test(NAME MonteCarlo.IssueCriteria COMMAND calibration_monte_carlo_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(MonteCarlo.IssueCriteria PROPERTIES LABELS integration PROCESSORS 2)
locoman_add_test(calibration_test unit SOURCES unit/calibration/calibration_test.cpp
                 LIBS locoman::calibration locoman::io locoman::mocap)
locoman_add_test(calibration_recordings_test integration SOURCES integration/calibration_recordings_test.cpp
                 LIBS locoman::calibration locoman::io locoman::mocap)
locoman_add_test(calibration_io_test unit SOURCES unit/calibration/calibration_io_test.cpp
                 LIBS locoman::calibration locoman::io locoman::mocap)
add_test(NAME calibrate.cli COMMAND ${CMAKE_COMMAND} -DLOCOMAN=$<TARGET_FILE:locoman> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/calibrate_cli -DPYTHON=/usr/bin/python3
         -P ${CMAKE_CURRENT_SOURCE_DIR}/integration/calibrate_cli_test.cmake)
set_tests_properties(calibrate.cli PROPERTIES LABELS integration)
# The foot spread replayed in closed loop in DART: nominal, ten perturbed plants, a control case (one test: one process).
locoman_add_test(replay_sim_test integration SOURCES integration/replay_sim_test.cpp LIBS locoman::experiment locoman::sim)
# ---- the plant (issue 16): pushes, model mismatch, faults ----
locoman_add_test(plant_test unit SOURCES unit/sim/plant_test.cpp LIBS locoman::sim locoman::io locoman::experiment)
# The largest impulse survived while standing, walking and in the low-level mode (bisection; three tests).
locoman_add_test(push_recovery_test integration SOURCES integration/push_recovery_test.cpp
                 LIBS locoman::sim locoman::io locoman::experiment locoman::mocap)
# Mocap dropouts, spikes, NaN samples, lost/reordered/duplicated datagrams, a lost joystick, injected solver failures.
locoman_add_test(fault_test integration SOURCES integration/fault_test.cpp
                 LIBS locoman::sim locoman::io locoman::experiment locoman::mocap)

# ---- sweep (issue 17): the local runner end to end on tiny gait sweeps; the Slurm backend on a real one-node Slurm ----
locoman_add_test(sweep_test integration SOURCES integration/sweep_test.cpp LIBS locoman::sweep yaml-cpp)
target_compile_definitions(sweep_test PRIVATE LOCOMAN_CLI="$<TARGET_FILE:locoman>")
add_dependencies(sweep_test locoman)
add_test(NAME sweep.slurm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/sweep_slurm_test.sh $<TARGET_FILE:locoman>
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/sweep_slurm)
# Skipped (77) only when the Slurm or munge binaries are absent or not root; 12 s here, the timeout guards a hang.
set_tests_properties(sweep.slurm PROPERTIES LABELS "integration;slurm" SKIP_RETURN_CODE 77 TIMEOUT 600)
# The shipped sweeps' notebooks, executed on reduced real runs of those sweeps (4 cases each; they read only
# results.csv and are stored without outputs).
add_test(NAME sweep.notebooks COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/sweep_notebooks_test.py
         $<TARGET_FILE:locoman> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/sweep_notebooks)
set_tests_properties(sweep.notebooks PROPERTIES LABELS integration TIMEOUT 900)

# ---- issue 20: resource limits on files (sparse multi-GB files, deep YAML, billion laughs, a million BVH joints) ----
locoman_add_test(resource_limits_test unit SOURCES unit/security/resource_limits_test.cpp
                 LIBS locoman::mocap locoman::qp locoman::io locoman::input locoman::trajectory locoman::model)

# Sensing and estimation: the sensor models and the floating-base EKF (closed forms, fallbacks, no allocation).
locoman_add_test(estimation_test unit SOURCES unit/estimation/sensors_test.cpp unit/estimation/estimator_test.cpp
  LIBS locoman::estimation locoman::io)
# The estimator against DART's truth in a closed-loop walk (noise on, the controllers on the estimate; control cases).
locoman_add_test(estimation_sim_test integration SOURCES integration/estimation_sim_test.cpp
  LIBS locoman::sim locoman::io locoman::experiment)

# ---- console: the web console's server and its control-loop side (issue 19) ----
find_package(nlohmann_json 3.11 REQUIRED)
locoman_add_test(console_test integration SOURCES integration/console_test.cpp
                 LIBS locoman::console locoman::experiment nlohmann_json::nlohmann_json)
# The page in a real browser (chromium-headless-shell through playwright-core, tools/web): skipped (77) with its
# reason when chromium, node >= 20 or playwright-core is missing. Screenshots in build/<preset>/tests/web_artifacts.
add_test(NAME console.browser
         COMMAND ${PROJECT_SOURCE_DIR}/tests/web/run_browser_tests.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:locoman>
                 ${CMAKE_CURRENT_BINARY_DIR}/web_artifacts)
# PROCESSORS 2: the simulation, the server and the software-rendering browser take both cores (ctest -j2 runs it alone).
set_tests_properties(console.browser PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 300 PROCESSORS 2)
