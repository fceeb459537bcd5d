pss_add_module(tiles
  SOURCES
    src/tiling.cpp
    src/tile_processing.cpp
    src/tile_ellipsoids.cpp
    src/tile_mesh.cpp
    src/tile_scales.cpp
  DEPS pss::surface pss::ellipsoids pss::io pss::common)
