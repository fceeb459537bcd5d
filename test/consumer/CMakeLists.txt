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

# The Debian package (cpack -G DEB), unpacked into a temporary root; the consumer project and
# examples/ build and run against it (the examples on bundled scans).
get_filename_component(pss_cmake_bin_dir ${CMAKE_COMMAND} DIRECTORY)
find_program(PSS_CPACK cpack HINTS ${pss_cmake_bin_dir})
find_program(PSS_DPKG_DEB dpkg-deb)
if(PSS_CPACK AND PSS_DPKG_DEB)
  add_test(NAME consumer.deb_package_and_examples
    COMMAND ${CMAKE_COMMAND}
      -DPSS_BUILD_DIR=${CMAKE_BINARY_DIR}
      -DPSS_CPACK=${PSS_CPACK}
      -DPSS_CONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
      -DPSS_EXAMPLES_SOURCE=${PROJECT_SOURCE_DIR}/examples
      -DPSS_PACKAGE_WORK=${CMAKE_CURRENT_BINARY_DIR}/package
      -DPSS_CXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DPSS_C_COMPILER=${CMAKE_C_COMPILER}
      -DPSS_BUILD_TYPE=${CMAKE_BUILD_TYPE}
      -DPSS_DATA_DIR=${PROJECT_SOURCE_DIR}/data
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_package.cmake)
  set_tests_properties(consumer.deb_package_and_examples PROPERTIES TIMEOUT 1200 RUN_SERIAL TRUE)
endif()
