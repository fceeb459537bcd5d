# cmake -P script behind the consumer test: install, configure, build, run.
file(REMOVE_RECURSE ${PSS_CONSUMER_WORK})
set(prefix ${PSS_CONSUMER_WORK}/prefix)
set(build ${PSS_CONSUMER_WORK}/build)

set(step_prefix consumer)
include(${CMAKE_CURRENT_LIST_DIR}/steps.cmake)

step("install" ${CMAKE_COMMAND} --install ${PSS_BUILD_DIR} --prefix ${prefix})
step("configure" ${CMAKE_COMMAND} -S ${PSS_CONSUMER_SOURCE} -B ${build}
     -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=${PSS_BUILD_TYPE}
     -DCMAKE_CXX_COMPILER=${PSS_CXX_COMPILER} -DCMAKE_C_COMPILER=${PSS_C_COMPILER})
step("build" ${CMAKE_COMMAND} --build ${build})
step("run" ${build}/app ${PSS_DATA_DIR}/sphere_1k.ply)
message(STATUS "consumer: ${step_output}")
if(NOT step_output MATCHES "projected 4 of 4 query points")
  message(FATAL_ERROR "consumer: unexpected output: ${step_output}")
endif()
# The installed tool runs as well.
if(EXISTS ${prefix}/bin/pss_project)
  step("installed pss_project -h" ${prefix}/bin/pss_project -h)
endif()
file(REMOVE_RECURSE ${PSS_CONSUMER_WORK})
