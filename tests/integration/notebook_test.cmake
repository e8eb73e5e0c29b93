# Executes the notebooks on fresh outputs of the command line (notebooks only read results).
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
execute_process(COMMAND ${LOCOMAN} gait --config ${SOURCE_DIR}/problems/icub/ismpc.yaml
                        --commands ${SOURCE_DIR}/problems/icub/commands/cusp.csv --duration 20 --out ${WORK_DIR}/gait
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "locoman gait failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env LOCOMAN_GAIT_DIR=${WORK_DIR}/gait PYDEVD_DISABLE_FILE_VALIDATION=1
                        /usr/bin/jupyter-nbconvert --to notebook --execute ${SOURCE_DIR}/notebooks/gait.ipynb
                        --output-dir ${WORK_DIR} --ExecutePreprocessor.timeout=120
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "notebooks/gait.ipynb failed:\n${out}\n${err}")
endif()
if(NOT EXISTS ${WORK_DIR}/gait/gait_notebook.png)
  message(FATAL_ERROR "the notebook did not draw the figure")
endif()
execute_process(COMMAND /usr/bin/python3 ${SOURCE_DIR}/scripts/plot_gait.py ${WORK_DIR}/gait RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK_DIR}/gait/gait.png)
  message(FATAL_ERROR "scripts/plot_gait.py failed")
endif()

# The walking notebook and script on a short closed-loop walk.
file(WRITE ${WORK_DIR}/walk_cmd.csv "t,vx,vy,omega\n0,0.15,0,0\n3,0,0,0\n")
execute_process(COMMAND ${LOCOMAN} sim walk --config ${SOURCE_DIR}/problems/icub/walk.yaml
                        --commands ${WORK_DIR}/walk_cmd.csv --duration 6 --out ${WORK_DIR}/walk
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "locoman sim walk failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env LOCOMAN_WALK_DIR=${WORK_DIR}/walk PYDEVD_DISABLE_FILE_VALIDATION=1
                        /usr/bin/jupyter-nbconvert --to notebook --execute ${SOURCE_DIR}/notebooks/walk.ipynb
                        --output-dir ${WORK_DIR} --ExecutePreprocessor.timeout=120
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "notebooks/walk.ipynb failed:\n${out}\n${err}")
endif()
if(NOT EXISTS ${WORK_DIR}/walk/walk_notebook.png)
  message(FATAL_ERROR "the walking notebook did not draw the figure")
endif()
execute_process(COMMAND /usr/bin/python3 ${SOURCE_DIR}/scripts/plot_walk.py ${WORK_DIR}/walk RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT EXISTS ${WORK_DIR}/walk/walk.png)
  message(FATAL_ERROR "scripts/plot_walk.py failed")
endif()
