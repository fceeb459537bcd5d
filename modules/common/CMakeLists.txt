pss_add_module(common
  SOURCES
    src/weight_kernels.cpp
    src/symmetric_eigen.cpp
    src/ellipsoid.cpp
    src/neighborhood.cpp
    src/util.cpp
  PCL_LIBS ${PCL_COMMON_LIBRARIES} ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
# PCL lists FLANN (and its lz4 dependency) only in PCL_LIBRARIES, not per component.
if(TARGET FLANN::FLANN)
  target_link_libraries(pss_common PUBLIC FLANN::FLANN)
endif()
