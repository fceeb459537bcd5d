pss_add_module(io
  SOURCES
    src/cloud_io.cpp
    src/cloud_reader.cpp
    src/file_checks.cpp
    src/atomic_file.cpp
    src/image_io.cpp
    src/mesh_io.cpp
    src/cell_complex_io.cpp
    src/triangle_mesh_io.cpp
  DEPS pss::common pss::cellcomplex
  PCL_LIBS ${PCL_IO_LIBRARIES})
# libpng (Debian libpng-dev, also pulled in by VTK) reads PNGs back (loadRgbPng).
find_package(PNG REQUIRED)
target_link_libraries(pss_io PRIVATE PNG::PNG)
