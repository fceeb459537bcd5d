# Unit tests of modules/surface (one binary per header, mirroring include/pss/surface).
pss_add_test(test_support_index test_support_index.cpp LIBS pss::surface)
pss_add_test(test_surface_samples test_surface_samples.cpp LIBS pss::surface)
pss_add_test(test_point_set_surface test_point_set_surface.cpp LIBS pss::surface)
pss_add_test(test_projection test_projection.cpp LIBS pss::surface)
# The bundled scan is read with pcl::io (tests only).
pss_add_test(test_pss_projection test_pss_projection.cpp LIBS pss::surface ${PCL_IO_LIBRARIES})
pss_add_test(test_ray_intersection test_ray_intersection.cpp LIBS pss::surface ${PCL_IO_LIBRARIES})
pss_add_test(test_orient_normals test_orient_normals.cpp LIBS pss::surface ${PCL_IO_LIBRARIES} ${PCL_FEATURES_LIBRARIES})
pss_add_test(test_pss_reconstruction test_pss_reconstruction.cpp LIBS pss::surface ${PCL_IO_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
pss_add_test(test_marching_cubes test_marching_cubes.cpp LIBS pss::surface)
pss_add_test(test_bounding_volume_hierarchy test_bounding_volume_hierarchy.cpp LIBS pss::surface)
pss_add_test(test_cloud_samples test_cloud_samples.cpp LIBS pss::surface)
pss_add_test(test_pinhole_camera test_pinhole_camera.cpp LIBS pss::surface)
