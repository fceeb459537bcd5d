pss_add_module(cellcomplex
  SOURCES
    src/cell_complex.cpp
    src/cell_projection.cpp
    src/mesh_complex.cpp
  DEPS pss::common)
