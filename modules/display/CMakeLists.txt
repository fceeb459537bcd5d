pss_add_module(display
  SOURCES
    src/quad_raster.cpp
    src/adaptive_display.cpp
  DEPS pss::surface)
