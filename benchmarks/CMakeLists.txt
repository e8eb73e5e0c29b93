find_package(benchmark REQUIRED)

# The same-run reference every timing row is given as a ratio to (dart_yardstick.hpp).
add_library(locoman_bench_reference STATIC dart_yardstick.cpp)
target_include_directories(locoman_bench_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(locoman_bench_reference PUBLIC benchmark::benchmark PRIVATE locoman::io locoman::model dart)
target_compile_definitions(locoman_bench_reference PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(locoman_bench_reference)
add_executable(model_kinematics_bench model_kinematics_bench.cpp)
target_include_directories(model_kinematics_bench PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(model_kinematics_bench PRIVATE locoman_bench_reference locoman::io locoman::model dart dart-utils-urdf benchmark::benchmark)
target_compile_definitions(model_kinematics_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(model_kinematics_bench)

add_executable(qp_bench qp_bench.cpp)
target_include_directories(qp_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qp_bench PRIVATE locoman_bench_reference locoman::qp benchmark::benchmark)
locoman_set_warnings(qp_bench)

add_executable(gait_bench gait_bench.cpp)
target_include_directories(gait_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gait_bench PRIVATE locoman_bench_reference locoman::gait benchmark::benchmark)
locoman_set_warnings(gait_bench)

add_executable(wbc_bench wbc_bench.cpp)
target_include_directories(wbc_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wbc_bench PRIVATE locoman_bench_reference locoman::wbc locoman::io locoman::experiment locoman::gait locoman::sim locoman::mocap benchmark::benchmark)
target_compile_definitions(wbc_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(wbc_bench)

add_executable(retarget_bench retarget_bench.cpp)
target_include_directories(retarget_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(retarget_bench PRIVATE locoman_bench_reference locoman::io locoman::retarget locoman::stabilizer benchmark::benchmark)
target_compile_definitions(retarget_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(retarget_bench)

add_executable(offline_bench offline_bench.cpp)
target_include_directories(offline_bench PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(offline_bench PRIVATE locoman::offline locoman::io dart benchmark::benchmark)
target_compile_definitions(offline_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(offline_bench)

add_executable(player_bench player_bench.cpp)
target_include_directories(player_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(player_bench PRIVATE locoman::trajectory benchmark::benchmark)
target_compile_definitions(player_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(player_bench)

# ipm's KKT factorisation (SparseLdl) against SuiteSparse LDL, the earlier kernel, on the Maros-Meszaros problems of
# $LOCOMAN_MM_DIR (default data/maros_meszaros), same matrices in the same loop.
add_executable(sparse_ldl_bench sparse_ldl_bench.cpp)
target_include_directories(sparse_ldl_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src
                                                    ${LOCOMAN_SUITESPARSE_INCLUDE_DIR})
target_link_libraries(sparse_ldl_bench PRIVATE locoman::qp ${LOCOMAN_LDL_LIBRARY} ${LOCOMAN_AMD_LIBRARY}
                                               ${LOCOMAN_SUITESPARSECONFIG_LIBRARY} benchmark::benchmark)
target_compile_definitions(sparse_ldl_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(sparse_ldl_bench)

# The same-run comparison of ipm with PIQP on a Maros-Meszaros folder: `cmake --build <dir> --target mm_compare`.
# PIQP stays outside the repository: LOCOMAN_PIQP_ANCHOR names the folder with its headers and compare_mm.sh.
set(LOCOMAN_PIQP_ANCHOR "" CACHE PATH "Folder with compare_mm.sh and PIQP's headers (the same-run reference)")
set(LOCOMAN_MM_FOLDER "${PROJECT_SOURCE_DIR}/data/maros_meszaros" CACHE PATH "Maros-Meszaros folder for mm_compare")
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_custom_target(mm_compare
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/mm_compare.py --locoman $<TARGET_FILE:locoman>
          --anchor "${LOCOMAN_PIQP_ANCHOR}" --folder "${LOCOMAN_MM_FOLDER}" --runs 5
  DEPENDS locoman USES_TERMINAL VERBATIM)

add_executable(calibration_bench calibration_bench.cpp)
target_include_directories(calibration_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/support
                           ${PROJECT_SOURCE_DIR}/tests/unit/calibration)
target_link_libraries(calibration_bench PRIVATE locoman_bench_reference locoman::calibration locoman::io locoman::mocap benchmark::benchmark)
target_compile_definitions(calibration_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     LOCOMAN_BINARY_DIR="${PROJECT_BINARY_DIR}")
locoman_set_warnings(calibration_bench)

# The multi-mode runtime's control tick per mode in the paper's experiment (same-run DART references).
add_executable(runtime_bench runtime_bench.cpp)
target_include_directories(runtime_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(runtime_bench PRIVATE locoman_bench_reference locoman::experiment benchmark::benchmark)
target_compile_definitions(runtime_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(runtime_bench)

# One floating-base estimator step against DART's computation of the same kinematic quantities in the same loop.
add_executable(estimation_bench estimation_bench.cpp)
target_include_directories(estimation_bench PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(estimation_bench PRIVATE locoman::estimation locoman::io locoman::model dart benchmark::benchmark)
target_compile_definitions(estimation_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(estimation_bench)

# The sweep runner's overhead per case against spawning the same command lines directly (posix_spawn + waitpid).
add_executable(sweep_bench sweep_bench.cpp)
target_include_directories(sweep_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sweep_bench PRIVATE locoman::sweep benchmark::benchmark)
target_compile_definitions(sweep_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               LOCOMAN_BINARY_DIR="${PROJECT_BINARY_DIR}"
                                               LOCOMAN_CLI="$<TARGET_FILE:locoman>")
add_dependencies(sweep_bench locoman)
locoman_set_warnings(sweep_bench)

# The control loop's tick with the web console and two clients against without it, same run (issue 19).
add_executable(console_bench console_bench.cpp)
target_include_directories(console_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(console_bench PRIVATE locoman::console locoman::experiment benchmark::benchmark)
target_compile_definitions(console_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locoman_set_warnings(console_bench)
