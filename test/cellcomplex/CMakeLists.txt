# Unit tests of modules/cellcomplex.
pss_add_test(test_cellcomplex test_cellcomplex.cpp LIBS pss::cellcomplex)
pss_add_test(test_mesh_complex test_mesh_complex.cpp LIBS pss::cellcomplex pss::io pss::surface)
pss_add_test(test_complex_ray test_complex_ray.cpp LIBS pss::cellcomplex pss::io)
pss_add_test(test_label_complex test_label_complex.cpp LIBS pss::cellcomplex pss::io)
pss_add_test(test_complex_figures test_complex_figures.cpp LIBS pss::cellcomplex)
pss_add_test(test_trim test_trim.cpp LIBS pss::cellcomplex pss::io)
