find_package(GTest REQUIRED)
include(GoogleTest)

# Seeded samplers of analytic surfaces shared by all tests (and the benchmarks).
include(${CMAKE_CURRENT_SOURCE_DIR}/support/support.cmake)

# pss_add_test(<name> <sources...> [LIBS ...]): one gtest binary, tests discovered by ctest.
function(pss_add_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE pss_test_support ${T_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE PSS_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endfunction()

foreach(dir common surface ellipsoids reduction floaters cellcomplex display io tiles apps reliability fuzz consumer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
