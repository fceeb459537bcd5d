pss_add_module(cellcomplex
  SOURCES
    src/cell_complex.cpp
    src/cell_projection.cpp
    src/mesh_complex.cpp
    src/label_complex.cpp
    src/complex_mesh.cpp
    src/complex_ray.cpp
    src/trim.cpp
  DEPS pss::common)
