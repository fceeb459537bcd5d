pss_add_test(test_tiles test_tiles.cpp LIBS pss::tiles pss::io)
pss_add_test(test_tile_ellipsoids test_tile_ellipsoids.cpp LIBS pss::tiles pss::ellipsoids)
pss_add_test(test_tile_mesh test_tile_mesh.cpp LIBS pss::tiles pss::io)
pss_add_test(test_tile_scales test_tile_scales.cpp LIBS pss::tiles pss::io)
