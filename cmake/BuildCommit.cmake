# Writes OUT (a header defining LOCOMAN_BUILD_COMMIT) from `git describe --always --dirty` in SOURCE_DIR; the file
# is rewritten only when the value changes, so only its includers recompile after a commit. Run at every build.
execute_process(COMMAND git describe --always --dirty --abbrev=40 WORKING_DIRECTORY ${SOURCE_DIR}
                RESULT_VARIABLE rc OUTPUT_VARIABLE commit ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0 OR commit STREQUAL "")
  set(commit "unknown")
endif()
set(text "#pragma once\n#define LOCOMAN_BUILD_COMMIT \"${commit}\"\n")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
else()
  set(old "")
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUT} "${text}")
endif()
