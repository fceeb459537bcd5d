# pcl::VoxelGrid and pcl::UniformSampling (suite reduction) are in pcl_filters; pcl::SACSegmentation
# (suite fidelity) in pcl_segmentation and pcl_sample_consensus.
find_package(PCL 1.13 REQUIRED COMPONENTS filters kdtree sample_consensus segmentation)
include(${PROJECT_SOURCE_DIR}/test/support/support.cmake)
add_executable(pss_bench pss_bench.cpp bench_projection.cpp bench_ellipsoids.cpp bench_render.cpp bench_mesh.cpp bench_reduction.cpp bench_floaters.cpp bench_fidelity.cpp bench_display.cpp bench_complex.cpp bench_tiles.cpp mesh_distance.cpp bench_common.cpp)
target_link_libraries(pss_bench PRIVATE pss_test_support pss::surface pss::ellipsoids pss::reduction pss::floaters pss::display pss::cellcomplex pss::io ${PCL_FILTERS_LIBRARIES} ${PCL_FEATURES_LIBRARIES} ${PCL_IO_LIBRARIES} ${PCL_SURFACE_LIBRARIES} ${PCL_SAMPLE_CONSENSUS_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES})
target_include_directories(pss_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test)
target_compile_definitions(pss_bench PRIVATE PSS_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
                           PSS_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# Suite tiles runs the tools: pss_project untiled, pss_tiles on 1 and 2 ranks (mpirun).
if(TARGET pss_tiles_tool AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(pss_bench PRIVATE PSS_BENCH_PROJECT_EXE="$<TARGET_FILE:pss_project>"
                             PSS_BENCH_TILES_EXE="$<TARGET_FILE:pss_tiles_tool>" PSS_BENCH_MPIRUN_EXE="${MPIEXEC_EXECUTABLE}")
  add_dependencies(pss_bench pss_project pss_tiles_tool)
else()
  target_compile_definitions(pss_bench PRIVATE PSS_BENCH_PROJECT_EXE="" PSS_BENCH_TILES_EXE="" PSS_BENCH_MPIRUN_EXE="")
endif()
