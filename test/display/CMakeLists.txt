# Unit tests of modules/display (one binary per header, mirroring include/pss/display).
pss_add_test(test_adaptive_display test_adaptive_display.cpp LIBS pss::display)
pss_add_test(test_quad_raster test_quad_raster.cpp LIBS pss::display)
