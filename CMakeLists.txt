cmake_minimum_required(VERSION 3.22)
project(locoman VERSION 0.1.0 DESCRIPTION "Multi-mode teleoperation of humanoid robots for loco-manipulation"
        LANGUAGES CXX)

# C++20: Eigen 3.4, DART 6.12, Ceres 2.1 and Ipopt 3.11 headers compile cleanly with it (checked on Debian 12).
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LOCOMAN_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (on in CI)" OFF)
option(LOCOMAN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LOCOMAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LOCOMAN_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(LOCOMAN_BUILD_FUZZERS "Build the libFuzzer targets (clang; the fuzz preset)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(LocomanModule)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(DART 6.12 REQUIRED COMPONENTS utils-urdf CONFIG)
find_package(yaml-cpp REQUIRED)
find_package(NLopt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)

set(LOCOMAN_SANITIZER_FLAGS "")
if(LOCOMAN_SANITIZE)
  # Eigen switches to its own aligned malloc under ASan (its glibc test excludes __SANITIZE_ADDRESS__), while
  # DART, built without ASan, uses plain malloc: matrices returned by DART would be freed with the wrong function.
  # glibc's malloc is 16-byte aligned on 64-bit Linux, which is all Eigen needs without AVX.
  set(LOCOMAN_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                              -DEIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_compile_options(${LOCOMAN_SANITIZER_FLAGS})
  add_link_options(-fsanitize=address,undefined)
endif()
if(LOCOMAN_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LOCOMAN_BUILD_FUZZERS needs clang (libFuzzer): use the fuzz preset")
  endif()
  # Coverage instrumentation for every library the targets link; the targets themselves link -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

add_subdirectory(src)

# The tests `.ci/run` repeats under ASan and UBSan (the `sanitize` presets; issue 20, docs/fuzzing.md): the
# parsers' seed replays and the unit and rt tests of the modules that parse input or run online without DART
# (core, qp, gait, stabilizer, mocap, trajectory). With LOCOMAN_SANITIZE_SUBSET_ONLY (the `sanitize` preset) the
# other GoogleTest executables are defined but neither registered with ctest nor built by `locoman_unit_rt_tests`,
# which then builds these alone; the `dev` preset builds and sanitises every test.
option(LOCOMAN_SANITIZE_SUBSET_ONLY "Define only the tests of LOCOMAN_SANITIZE_SUBSET" OFF)
set(LOCOMAN_SANITIZE_SUBSET
    core_test qp_ipm_test qp_builder_test qp_agreement_test qp_reference_test qp_qps_test qp_active_set_test
    qp_sparse_ldl_test qp_nlp_test gait_test stabilizer_test mocap_test trajectory_test trajectory_rt_test
    fuzz_replay_bvh fuzz_replay_mvnx fuzz_replay_yarp_log fuzz_replay_mxtp fuzz_replay_endpoint fuzz_replay_qps
    fuzz_replay_timeline fuzz_replay_trajectory fuzz_replay_urdf fuzz_replay_gait_commands)

if(LOCOMAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LOCOMAN_BUILD_FUZZERS OR LOCOMAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(fuzz)
endif()
if(LOCOMAN_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# ---- Package export: find_package(locoman) gives locoman::core, locoman::model, locoman::io ----
install(DIRECTORY include/locoman DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT locomanTargets NAMESPACE locoman:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/locoman)
configure_package_config_file(cmake/locomanConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/locomanConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/locoman)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/locomanConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/locomanConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/locomanConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/locoman)
install(DIRECTORY models problems DESTINATION ${CMAKE_INSTALL_DATADIR}/locoman
        PATTERN "*.py" EXCLUDE)
