# Unit tests of modules/ellipsoids (one binary per header, mirroring include/pss/ellipsoids).
pss_add_test(test_covariance_ellipsoid test_covariance_ellipsoid.cpp LIBS pss::ellipsoids)
pss_add_test(test_covariance_ellipsoid_options test_covariance_ellipsoid_options.cpp LIBS pss::ellipsoids)
pss_add_test(test_covariance_ellipsoid_pipeline test_covariance_ellipsoid_pipeline.cpp LIBS pss::ellipsoids)
pss_add_test(test_ellipsoid_orientation test_ellipsoid_orientation.cpp LIBS pss::ellipsoids)
pss_add_test(test_ellipsoid_sink test_ellipsoid_sink.cpp LIBS pss::ellipsoids)
# The adapter's tests include the anisotropic surface built from its ellipsoids.
pss_add_test(test_covariance_ellipsoid_estimation test_covariance_ellipsoid_estimation.cpp LIBS pss::ellipsoids pss::surface)
