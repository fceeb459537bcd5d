# Unit tests of modules/ellipsoids (and the surface built from its ellipsoids).
pss_add_test(test_covariance_ellipsoid test_covariance_ellipsoid.cpp LIBS pss::ellipsoids pss::surface)
