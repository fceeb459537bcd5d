add_executable(pss_bench pss_bench.cpp bench_projection.cpp bench_common.cpp)
target_link_libraries(pss_bench PRIVATE pss_test_support pss::surface ${PCL_IO_LIBRARIES} ${PCL_SURFACE_LIBRARIES})
target_include_directories(pss_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test)
target_compile_definitions(pss_bench PRIVATE PSS_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
