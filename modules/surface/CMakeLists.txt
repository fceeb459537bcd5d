pss_add_module(surface
  SOURCES
    src/support_index.cpp
    src/point_set_surface.cpp
    src/projection.cpp
    src/cloud_samples.cpp
    src/pss_projection.cpp
  DEPS pss::common
  PCL_LIBS ${PCL_SURFACE_LIBRARIES})
