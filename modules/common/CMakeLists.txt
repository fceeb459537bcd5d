pss_add_module(common
  SOURCES
    src/weight_kernels.cpp
    src/eigen3.cpp
    src/support.cpp
    src/neighborhood.cpp
  PCL_LIBS ${PCL_COMMON_LIBRARIES} ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
