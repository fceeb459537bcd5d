# The seeded samplers and mesh checks (test/support), shared by the tests and the benchmarks; defined once.
if(NOT TARGET pss_test_support)
  add_library(pss_test_support STATIC ${CMAKE_CURRENT_LIST_DIR}/samplers.cpp ${CMAKE_CURRENT_LIST_DIR}/mesh_checks.cpp)
  target_include_directories(pss_test_support PUBLIC ${CMAKE_CURRENT_LIST_DIR}/..)
  target_link_libraries(pss_test_support PUBLIC pss::surface)
endif()
