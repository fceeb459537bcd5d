pss_add_module(floaters
  SOURCES
    src/local_feature_size.cpp
    src/floater_resampler.cpp
    src/floater_resampling.cpp
  DEPS pss::surface
  PCL_LIBS ${PCL_SURFACE_LIBRARIES})
