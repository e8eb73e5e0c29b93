# `locoman calibrate` end to end: a progress line per stage, the operator file and the report CSVs, the report PNG
# by scripts/plot_calibration.py, a retargeting configuration naming the written file, and bad input (exit 2).
# Run by ctest as: cmake -DLOCOMAN=... -DSOURCE_DIR=... -DWORK_DIR=... -DPYTHON=... -P calibrate_cli_test.cmake
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

include(${CMAKE_CURRENT_LIST_DIR}/cli_common.cmake)

run(0 calibrate --help)
expect_contains("--recording")
expect_contains("--out")

set(op ${WORK_DIR}/operators/nbox.yaml)
run(0 calibrate --recording data/xsens_recordings/N-box --out ${op} --report ${WORK_DIR}/report)
foreach(stage "[read]" "[stage H]" "[data]" "[stage R]" "[covariance]" "[bootstrap]" "[write]")
  expect_contains("${stage}")
endforeach()
expect_contains("head ")
foreach(f ${op} ${WORK_DIR}/report/residuals.csv ${WORK_DIR}/report/ratios.csv)
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "missing ${f}")
  endif()
endforeach()
file(READ ${op} text)
foreach(key "ratios:" "sigma_bootstrap:" "static:" "identified:" "correlations:" "residual_rms:" "outlier_share:"
            "frames_used:" "data_hash: fnv1a64:" "commit:")
  string(FIND "${text}" "${key}" pos)
  if(pos EQUAL -1)
    message(FATAL_ERROR "operator file without '${key}':\n${text}")
  endif()
endforeach()

# The report PNG.
execute_process(COMMAND ${PYTHON} ${SOURCE_DIR}/scripts/plot_calibration.py ${WORK_DIR}/report RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK_DIR}/report/calibration.png)
  message(FATAL_ERROR "plot_calibration.py failed (${rc}):\n${out}\n${err}")
endif()

# A retargeting configuration naming the file drives the low-level mode's config reader (sim retarget reads it).
file(READ ${SOURCE_DIR}/problems/icub/retargeting.yaml rt)
string(REGEX REPLACE "limb_ratios:[^\n]*\n(  [^\n]*\n)*" "limb_ratios: {operator: operators/nbox.yaml, unidentified: static}\n" rt "${rt}")
file(WRITE ${WORK_DIR}/retargeting.yaml "${rt}")
file(READ ${SOURCE_DIR}/problems/icub/retarget.yaml sim)
string(REPLACE "robot: robot.yaml" "robot: ${SOURCE_DIR}/problems/icub/robot.yaml" sim "${sim}")
string(REPLACE "retargeting: retargeting.yaml" "retargeting: retargeting.yaml" sim "${sim}")
file(WRITE ${WORK_DIR}/retarget.yaml "${sim}")
run(0 sim retarget --config ${WORK_DIR}/retarget.yaml --recording data/xsens_recordings/T-N --duration 0.6
    --out ${WORK_DIR}/sim)

# Bad input: exit 2, the message says what and where.
run(2 calibrate --recording /nonexistent --out ${WORK_DIR}/x.yaml)
expect_contains("/nonexistent")
file(MAKE_DIRECTORY ${WORK_DIR}/no_pos)
file(COPY ${SOURCE_DIR}/data/xsens_recordings/N-box/jointAngles ${SOURCE_DIR}/data/xsens_recordings/N-box/COM
     DESTINATION ${WORK_DIR}/no_pos)
run(2 calibrate --recording ${WORK_DIR}/no_pos --out ${WORK_DIR}/x.yaml)
expect_contains("no segment positions")
run(2 calibrate --recording data/xsens_recordings/N-box --take 1 --out ${WORK_DIR}/x.yaml)
file(WRITE ${WORK_DIR}/bad.yaml "schema_version: 1\nrobot: robot.yaml\n")
run(2 calibrate --recording data/xsens_recordings/N-box --config ${WORK_DIR}/bad.yaml --out ${WORK_DIR}/x.yaml)
expect_contains("bad.yaml")
expect_contains("retargeting")
