# Executes notebooks/retarget.ipynb and scripts/plot_retarget.py on a fresh `locoman sim retarget` output.
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
execute_process(COMMAND ${LOCOMAN} sim retarget --config ${SOURCE_DIR}/problems/icub/retarget.yaml
                        --recording ${SOURCE_DIR}/data/xsens_recordings/T-N --out ${WORK_DIR}/retarget
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "locoman sim retarget failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env LOCOMAN_RETARGET_DIR=${WORK_DIR}/retarget PYDEVD_DISABLE_FILE_VALIDATION=1
                        /usr/bin/jupyter-nbconvert --to notebook --execute ${SOURCE_DIR}/notebooks/retarget.ipynb
                        --output-dir ${WORK_DIR} --ExecutePreprocessor.timeout=120
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "notebooks/retarget.ipynb failed:\n${out}\n${err}")
endif()
if(NOT EXISTS ${WORK_DIR}/retarget/retarget_notebook.png)
  message(FATAL_ERROR "the notebook did not draw the figure")
endif()
execute_process(COMMAND /usr/bin/python3 ${SOURCE_DIR}/scripts/plot_retarget.py ${WORK_DIR}/retarget RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK_DIR}/retarget/retarget.png)
  message(FATAL_ERROR "scripts/plot_retarget.py failed")
endif()
