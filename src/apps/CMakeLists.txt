add_executable(locoman main.cpp model_commands.cpp qp_commands.cpp gait_commands.cpp mocap_commands.cpp
               sim_commands.cpp sim_retarget_commands.cpp
               offline_commands.cpp)
target_sources(locoman PRIVATE gamepad_commands.cpp run_commands.cpp)
target_include_directories(locoman PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(locoman PRIVATE locoman::io locoman::experiment locoman::model locoman::qp locoman::gait locoman::mocap locoman::sim
                      locoman::offline locoman::verify CLI11::CLI11)
target_link_libraries(locoman PRIVATE locoman::input)
target_sources(locoman PRIVATE calibrate_commands.cpp)
target_link_libraries(locoman PRIVATE locoman::calibration)
locoman_set_warnings(locoman)
install(TARGETS locoman EXPORT locomanTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `locoman optimise` draws trajectory.png with this script.
target_compile_definitions(locoman PRIVATE LOCOMAN_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
# `locoman sweep` (issue 17)
target_sources(locoman PRIVATE sweep_commands.cpp)
target_link_libraries(locoman PRIVATE locoman::sweep)
# `--console` of the closed-loop commands (issue 19)
target_link_libraries(locoman PRIVATE locoman::console)
