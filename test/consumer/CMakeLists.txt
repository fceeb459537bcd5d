# Installs this build into a temporary prefix, then configures, builds and runs a tiny
# consumer project against it with find_package(pss): proves the exported package works.
set(PSS_CONSUMER_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
add_test(NAME consumer.find_package_and_link
  COMMAND ${CMAKE_COMMAND}
    -DPSS_BUILD_DIR=${CMAKE_BINARY_DIR}
    -DPSS_CONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
    -DPSS_CONSUMER_WORK=${PSS_CONSUMER_WORK}
    -DPSS_CXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DPSS_C_COMPILER=${CMAKE_C_COMPILER}
    -DPSS_BUILD_TYPE=${CMAKE_BUILD_TYPE}
    -DPSS_DATA_DIR=${PROJECT_SOURCE_DIR}/data
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(consumer.find_package_and_link PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
