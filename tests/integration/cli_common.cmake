# Shared by the command-line tests (cmake -P): run(expected_code ARGS...) runs ${LOCOMAN} in ${SOURCE_DIR} and
# keeps its stdout and stderr in OUT; expect_contains(text) fails unless OUT holds the text.
function(run expected_code)
  execute_process(COMMAND ${LOCOMAN} ${ARGN} WORKING_DIRECTORY ${SOURCE_DIR}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL expected_code)
    message(FATAL_ERROR "locoman ${ARGN}: exit ${rc}, expected ${expected_code}\nstdout:\n${out}\nstderr:\n${err}")
  endif()
  set(OUT "${out}${err}" PARENT_SCOPE)
endfunction()

function(expect_contains text)
  string(FIND "${OUT}" "${text}" pos)
  if(pos EQUAL -1)
    message(FATAL_ERROR "expected output to contain '${text}', got:\n${OUT}")
  endif()
endfunction()
