pss_add_module(reduction
  SOURCES
    src/proxy_fit.cpp
    src/flooding.cpp
    src/variational_reduction.cpp
    src/proxy_insertion.cpp
    src/proxy_reduction.cpp
  DEPS pss::common
  PCL_LIBS ${PCL_SURFACE_LIBRARIES} ${PCL_SEARCH_LIBRARIES})
