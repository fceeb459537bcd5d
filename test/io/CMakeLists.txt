# Unit tests of modules/io (one binary per header, mirroring include/pss/io).
pss_add_test(test_cloud_io test_cloud_io.cpp LIBS pss::io)
pss_add_test(test_image_io test_image_io.cpp LIBS pss::io)
pss_add_test(test_mesh_io test_mesh_io.cpp LIBS pss::io)
pss_add_test(test_cell_complex_io test_cell_complex_io.cpp LIBS pss::io pss::cellcomplex)
