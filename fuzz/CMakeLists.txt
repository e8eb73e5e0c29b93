# Fuzz targets: one per parser of untrusted input, and the MXTP assembler fed datagram sequences.
#
# - With LOCOMAN_BUILD_FUZZERS (the `fuzz` preset: clang, -fsanitize=fuzzer,address,undefined) each target is a
#   libFuzzer binary `fuzz_<name>`, and `ctest --preset fuzz` runs each one for a bounded number of inputs (label
#   fuzz) from its seed corpus (fuzz/corpus/<name>, made from the shipped data) and its kept reproducers
#   (fuzz/regressions/<name>), with its dictionary (fuzz/dict/<name>.dict) where the format is text.
# - In the normal build (tests on) each target is also linked with a plain driver (replay_main.cpp) as
#   `fuzz_replay_<name>`: the test `fuzz_replay.<name>` (label unit) runs it on the same seeds and reproducers, so
#   every finding stays a regression test of the suite, under GCC and, in the sanitiser build, under ASan+UBSan.
#
# Long runs: scripts/run_fuzzers.sh (docs/fuzzing.md).

set(LOCOMAN_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})
# Inputs per target in the short run: a bounded amount of work, not a bounded time (no test may depend on the
# host's speed).
set(LOCOMAN_FUZZ_SHORT_RUNS 2000 CACHE STRING "inputs per fuzz target in the ctest short run")

if(LOCOMAN_BUILD_FUZZERS)
  add_custom_target(fuzzers)
endif()

function(locoman_add_fuzzer name)
  # SOURCES and LIBS: what both builds compile and link besides the target; FUZZER_SOURCES and FUZZER_LIBS, if
  # given, replace them in the libFuzzer build (the io-linked parsers there compile only the sources they use,
  # not the io library, which drags the DART- and Ceres-heavy offline and calibration modules into the clang build).
  cmake_parse_arguments(ARG "" "MAX_LEN" "SOURCES;LIBS;FUZZER_SOURCES;FUZZER_LIBS" ${ARGN})
  if(NOT ARG_FUZZER_SOURCES AND NOT ARG_FUZZER_LIBS)
    set(ARG_FUZZER_SOURCES ${ARG_SOURCES})
    set(ARG_FUZZER_LIBS ${ARG_LIBS})
  endif()
  if(NOT ARG_MAX_LEN)
    set(ARG_MAX_LEN 16384)
  endif()
  set(corpus ${LOCOMAN_FUZZ_DIR}/corpus/${name})
  set(regressions ${LOCOMAN_FUZZ_DIR}/regressions/${name})
  set(dict ${LOCOMAN_FUZZ_DIR}/dict/${name}.dict)
  set(inputs ${corpus})
  if(EXISTS ${regressions})
    list(APPEND inputs ${regressions})
  endif()
  if(LOCOMAN_BUILD_FUZZERS)
    add_executable(fuzz_${name} ${name}_fuzz.cpp ${ARG_FUZZER_SOURCES})
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${LOCOMAN_FUZZ_DIR})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_FUZZER_LIBS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${name})
    set(options -runs=${LOCOMAN_FUZZ_SHORT_RUNS} -seed=1 -max_len=${ARG_MAX_LEN} -timeout=10 -rss_limit_mb=2048
                -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}-)
    if(EXISTS ${dict})
      list(APPEND options -dict=${dict})
    endif()
    # The first directory receives the new inputs libFuzzer finds (in the build tree); the others are read only.
    # (corpus_short: not the long runs' corpus, which grows to hundreds of inputs and slows the short run.)
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_short/${name})
    file(MAKE_DIRECTORY ${work} ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
    add_test(NAME fuzz.${name} COMMAND fuzz_${name} ${options} ${work} ${inputs})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 900 ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
  elseif(LOCOMAN_BUILD_TESTS AND (NOT LOCOMAN_SANITIZE_SUBSET_ONLY OR fuzz_replay_${name} IN_LIST LOCOMAN_SANITIZE_SUBSET))
    add_executable(fuzz_replay_${name} ${name}_fuzz.cpp replay_main.cpp ${ARG_SOURCES})
    target_include_directories(fuzz_replay_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${LOCOMAN_FUZZ_DIR})
    target_link_libraries(fuzz_replay_${name} PRIVATE ${ARG_LIBS})
    locoman_set_warnings(fuzz_replay_${name})
    add_test(NAME fuzz_replay.${name} COMMAND fuzz_replay_${name} ${inputs})
    set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS unit ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}")
    if(TARGET locoman_unit_rt_tests)
      add_dependencies(locoman_unit_rt_tests fuzz_replay_${name})
    endif()
  endif()
endfunction()

locoman_add_fuzzer(bvh LIBS locoman::mocap)
locoman_add_fuzzer(mvnx LIBS locoman::mocap)
locoman_add_fuzzer(yarp_log LIBS locoman::mocap)
locoman_add_fuzzer(mxtp MAX_LEN 4096 LIBS locoman::mocap)
locoman_add_fuzzer(endpoint MAX_LEN 256 LIBS locoman::mocap)
locoman_add_fuzzer(qps LIBS locoman::qp)
locoman_add_fuzzer(timeline LIBS locoman::input)
# io::parseCommands is io/commands.cpp alone (the gait's CommandSchedule): no need for the io library.
locoman_add_fuzzer(gait_commands SOURCES ${PROJECT_SOURCE_DIR}/src/io/commands.cpp LIBS locoman::gait)
locoman_add_fuzzer(trajectory LIBS locoman::trajectory)
locoman_add_fuzzer(urdf LIBS locoman::model)
# The YAML readers' sources and what they call (the model for the robot description, the gait, input and
# calibration settings' checks, the offline motion's phase names), without io's offline and experiment code.
set(LOCOMAN_FUZZ_YAML_SOURCES)
foreach(f io/yaml_reader io/robot_config io/gait_config io/gamepad_config io/motion_config io/operator_file
          io/calibration_config offline/motion)
  list(APPEND LOCOMAN_FUZZ_YAML_SOURCES ${PROJECT_SOURCE_DIR}/src/${f}.cpp)
endforeach()
locoman_add_fuzzer(yaml LIBS locoman::io FUZZER_SOURCES ${LOCOMAN_FUZZ_YAML_SOURCES}
                   FUZZER_LIBS locoman::model locoman::gait locoman::input locoman::calibration yaml-cpp)
