# Executes every notebook, and the script that draws the same figure, on a fresh output of the command line
# (notebooks only read results).
# Run by ctest as: cmake -DLOCOMAN=... -DSOURCE_DIR=... -DWORK_DIR=... -P notebook_test.cmake
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

# check_notebook(NAME ENV_VAR ARGS...): runs `locoman ARGS... --out WORK_DIR/NAME`, executes notebooks/NAME.ipynb
# with ENV_VAR set to that folder and scripts/plot_NAME.py on it, and checks that both drew their figure.
function(check_notebook name env_var)
  set(dir ${WORK_DIR}/${name})
  execute_process(COMMAND ${LOCOMAN} ${ARGN} --out ${dir} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "locoman ${ARGN} failed: ${rc}\n${err}")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} -E env ${env_var}=${dir} PYDEVD_DISABLE_FILE_VALIDATION=1
                          /usr/bin/jupyter-nbconvert --to notebook --execute ${SOURCE_DIR}/notebooks/${name}.ipynb
                          --output-dir ${WORK_DIR} --ExecutePreprocessor.timeout=600
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "notebooks/${name}.ipynb failed:\n${out}\n${err}")
  endif()
  if(NOT EXISTS ${dir}/${name}_notebook.png)
    message(FATAL_ERROR "notebooks/${name}.ipynb did not draw the figure")
  endif()
  execute_process(COMMAND /usr/bin/python3 ${SOURCE_DIR}/scripts/plot_${name}.py ${dir} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR NOT EXISTS ${dir}/${name}.png)
    message(FATAL_ERROR "scripts/plot_${name}.py failed")
  endif()
endfunction()

check_notebook(gait LOCOMAN_GAIT_DIR gait --config ${SOURCE_DIR}/problems/icub/ismpc.yaml
               --commands ${SOURCE_DIR}/problems/icub/commands/cusp.csv --duration 20)
file(WRITE ${WORK_DIR}/walk_cmd.csv "t,vx,vy,omega\n0,0.15,0,0\n3,0,0,0\n")
check_notebook(walk LOCOMAN_WALK_DIR sim walk --config ${SOURCE_DIR}/problems/icub/walk.yaml
               --commands ${WORK_DIR}/walk_cmd.csv --duration 6)
check_notebook(retarget LOCOMAN_RETARGET_DIR sim retarget --config ${SOURCE_DIR}/problems/icub/retarget.yaml
               --recording ${SOURCE_DIR}/data/xsens_recordings/T-N)
# The multi-mode runtime: the paper's experiment, its first 12 s (walking to the box, the stop).
check_notebook(run LOCOMAN_RUN_DIR run ${SOURCE_DIR}/problems/icub/pick_box.yaml --duration 12)
