# An outside project that uses an installed locoman through find_package.
cmake_minimum_required(VERSION 3.22)
project(locoman_consumer LANGUAGES CXX)
find_package(locoman 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE locoman::io locoman::model locoman::qp)
target_compile_definitions(consumer PRIVATE LOCOMAN_DATA_DIR="${locoman_DATA_DIR}")
