# Unit tests of modules/ellipsoids (one binary per header, mirroring include/pss/ellipsoids).
pss_add_test(test_covariance_ellipsoid test_covariance_ellipsoid.cpp LIBS pss::ellipsoids)
# The adapter's tests include the anisotropic surface built from its ellipsoids.
pss_add_test(test_covariance_ellipsoid_estimation test_covariance_ellipsoid_estimation.cpp LIBS pss::ellipsoids pss::surface)
