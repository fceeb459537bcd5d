# Unit tests of modules/common (one binary per header, mirroring include/pss/common).
pss_add_test(test_weight_kernels test_weight_kernels.cpp LIBS pss::common)
pss_add_test(test_symmetric_eigen test_symmetric_eigen.cpp LIBS pss::common)
pss_add_test(test_large_buffer test_large_buffer.cpp LIBS pss::common)
pss_add_test(test_exceptions test_exceptions.cpp LIBS pss::common)
pss_add_test(test_status test_status.cpp LIBS pss::common)
# PCD round trips of the custom point types need pcl_io (tests only; modules never link it).
pss_add_test(test_point_types test_point_types.cpp LIBS pss::common ${PCL_IO_LIBRARIES})
pss_add_test(test_neighborhood test_neighborhood.cpp LIBS pss::common)
pss_add_test(test_neighbor_graph test_neighbor_graph.cpp LIBS pss::common)
pss_add_test(test_normal_orientation test_normal_orientation.cpp LIBS pss::common)
pss_add_test(test_morton test_morton.cpp LIBS pss::common)
