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
add_executable(calibration_bench calibration_bench.cpp)
target_include_directories(calibration_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/support
                           ${PROJECT_SOURCE_DIR}/tests/unit/calibration)
target_link_libraries(calibration_bench PRIVATE locoman_bench_reference locoman::calibration locoman::io locoman::mocap benchmark::benchmark)
target_compile_definitions(calibration_bench PRIVATE LOCOMAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     LOCOMAN_BINARY_DIR="${PROJECT_BINARY_DIR}")
locoman_set_warnings(calibration_bench)
