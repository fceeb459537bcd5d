# Unit tests of modules/surface (one binary per header, mirroring include/pss/surface).
pss_add_test(test_support_index test_support_index.cpp LIBS pss::surface)
pss_add_test(test_point_set_surface test_point_set_surface.cpp test_point_set_surface_view.cpp LIBS pss::surface)
pss_add_test(test_projection test_projection.cpp LIBS pss::surface)
# The bundled scan is read with pcl::io (tests only).
pss_add_test(test_pss_projection test_pss_projection.cpp LIBS pss::surface ${PCL_IO_LIBRARIES})
pss_add_test(test_ray_intersection test_ray_intersection.cpp LIBS pss::surface ${PCL_IO_LIBRARIES})
pss_add_test(test_orient_normals test_orient_normals.cpp LIBS pss::surface ${PCL_IO_LIBRARIES} ${PCL_FEATURES_LIBRARIES})
pss_add_test(test_pss_reconstruction test_pss_reconstruction.cpp LIBS pss::surface ${PCL_IO_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
