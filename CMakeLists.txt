cmake_minimum_required(VERSION 3.16)
# C is required: Debian's PCL config pulls in VTK, whose MPI target needs the C language.
project(pss VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PSS_BUILD_TESTS "Build the unit tests" ON)
option(PSS_BUILD_APPS "Build the command-line tools" ON)
option(PSS_BUILD_BENCH "Build the benchmarks" ON)
option(PSS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PSS_BUILD_FUZZERS "Build the libFuzzer targets of test/fuzz (clang only; instruments everything with ASan+UBSan)" OFF)
option(PSS_USE_CCACHE "Use ccache when available" ON)

if(PSS_USE_CCACHE)
  find_program(PSS_CCACHE ccache)
  if(PSS_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${PSS_CCACHE})
  endif()
endif()

find_package(PCL 1.13 REQUIRED COMPONENTS common search kdtree surface io features)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)

if(PSS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PSS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PSS_BUILD_FUZZERS needs clang (configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PssModule)
include(GNUInstallDirs)

add_subdirectory(modules/common)
add_subdirectory(modules/ellipsoids)
add_subdirectory(modules/surface)
add_subdirectory(modules/reduction)
add_subdirectory(modules/floaters)
add_subdirectory(modules/cellcomplex)
add_subdirectory(modules/display)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/modules/io/src/cloud_io.cpp)
  add_subdirectory(modules/io)
  add_subdirectory(modules/tiles)
endif()

if(PSS_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(PSS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PSS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
elseif(PSS_BUILD_FUZZERS)
  add_subdirectory(test/fuzz)  # the fuzz targets alone (scripts/run_fuzz.sh)
endif()

# Install and export, so that find_package(pss) + target_link_libraries(app pss::surface) work.
include(CMakePackageConfigHelpers)
install(EXPORT pssTargets NAMESPACE pss:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pss)
configure_package_config_file(cmake/pssConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pssConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pss)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pssConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pssConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pssConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pss)

# API reference of the public headers: cmake --build build --target doc (build/doc/html).
# Doxygen warnings are errors (docs/doxygen/Doxyfile.in); the test doc.public_headers runs it.
find_package(Doxygen QUIET)
if(DOXYGEN_FOUND)
  file(GLOB pss_doc_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/modules/*/include)
  set(PSS_DOC_INPUT "")
  foreach(d ${pss_doc_dirs})
    string(APPEND PSS_DOC_INPUT " \"${d}\"")
  endforeach()
  set(PSS_DOC_STRIP "${PSS_DOC_INPUT}")
  set(PSS_DOC_OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/doc)
  configure_file(docs/doxygen/Doxyfile.in ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile @ONLY)
  add_custom_target(doc
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PSS_DOC_OUTPUT}
    COMMAND ${DOXYGEN_EXECUTABLE} ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "Doxygen: API reference in ${PSS_DOC_OUTPUT}/html (warnings are errors)"
    VERBATIM)
  if(PSS_BUILD_TESTS)
    add_test(NAME doc.public_headers_without_warnings
      COMMAND ${CMAKE_COMMAND} --build ${CMAKE_CURRENT_BINARY_DIR} --target doc)
  endif()
else()
  message(STATUS "Doxygen not found: no doc target (scripts/install_deps.sh installs it)")
endif()

# A Debian package of the libraries, headers, CMake package and tools: cpack -G DEB (in the
# build directory). The test consumer.deb_package_and_examples builds one, unpacks it into a
# temporary root, and builds and runs the consumer project and examples/ against it.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME pss)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Point set surfaces for the Point Cloud Library (libraries, headers, tools)")
set(CPACK_PACKAGE_CONTACT "PSS developers <pss@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libpcl-dev (>= 1.13), libeigen3-dev, libpng-dev, libomp-dev")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
include(CPack)
