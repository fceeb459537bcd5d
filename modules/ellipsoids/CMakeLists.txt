pss_add_module(ellipsoids
  SOURCES
    src/covariance_ellipsoid.cpp
    src/covariance_ellipsoid_pipeline.cpp
    src/ellipsoid_orientation.cpp
    src/covariance_ellipsoid_estimation.cpp
  DEPS pss::common
  PCL_LIBS ${PCL_FEATURES_LIBRARIES})
