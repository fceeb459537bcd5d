pss_add_module(ellipsoids
  SOURCES
    src/covariance_ellipsoid.cpp
    src/grid_knn.cpp
    src/knn_graph.cpp
    src/neighbor_graph.cpp
    src/orientation.cpp
    src/covariance_ellipsoid_estimation.cpp
  DEPS pss::common
  PCL_LIBS ${PCL_FEATURES_LIBRARIES})
# nanoflann is header-only (libnanoflann-dev); only the kNN graph source includes it.
find_path(PSS_NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
target_include_directories(pss_ellipsoids PRIVATE ${PSS_NANOFLANN_INCLUDE_DIR})
