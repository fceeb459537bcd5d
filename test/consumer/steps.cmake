# step(NAME COMMAND...) for the cmake -P scripts of test/consumer: runs the command, fails the
# script with its output when it exits non-zero, and leaves its standard output in step_output.
# The caller sets step_prefix (the word its messages start with).
function(step name)
  message(STATUS "${step_prefix}: ${name}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${step_prefix}: ${name} failed (${rc})\n${out}\n${err}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()
