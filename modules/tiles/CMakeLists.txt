pss_add_module(tiles
  SOURCES
    src/tiling.cpp
    src/tile_processing.cpp
  DEPS pss::surface pss::io pss::common)
