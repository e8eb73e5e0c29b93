add_executable(locoman main.cpp model_commands.cpp qp_commands.cpp gait_commands.cpp mocap_commands.cpp
               sim_commands.cpp sim_retarget_commands.cpp calibrate_commands.cpp)
target_include_directories(locoman PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(locoman PRIVATE locoman::io locoman::model locoman::qp locoman::gait locoman::mocap locoman::sim
                      CLI11::CLI11)
target_link_libraries(locoman PRIVATE locoman::calibration)
locoman_set_warnings(locoman)
install(TARGETS locoman EXPORT locomanTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
