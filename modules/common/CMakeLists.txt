pss_add_module(common
  SOURCES
    src/weight_kernels.cpp
    src/symmetric_eigen.cpp
    src/ellipsoid.cpp
    src/neighborhood.cpp
    src/neighbor_graph.cpp
    src/knn_graph.cpp
    src/grid_knn.cpp
    src/normal_orientation.cpp
    src/util.cpp
  PCL_LIBS ${PCL_COMMON_LIBRARIES} ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
# PCL lists FLANN (and its lz4 dependency) only in PCL_LIBRARIES, not per component.
if(TARGET FLANN::FLANN)
  target_link_libraries(pss_common PUBLIC FLANN::FLANN)
endif()
# nanoflann is header-only (libnanoflann-dev) and private: only src/knn_graph.cpp includes it.
find_path(PSS_NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
target_include_directories(pss_common PRIVATE ${PSS_NANOFLANN_INCLUDE_DIR})
