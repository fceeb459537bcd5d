# PSS examples: small programs that build against the installed package, as a user's own
# project would. Outside this tree:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/path/to/pss/prefix
#   cmake --build build-examples
# CI builds and runs them against an installed copy (test examples.build_and_run).
cmake_minimum_required(VERSION 3.16)
# C is needed because Debian's PCL config pulls in VTK, whose MPI target needs it.
project(pss_examples C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(pss REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters visualization)

add_executable(scan_cleaning scan_cleaning.cpp)
target_link_libraries(scan_cleaning PRIVATE pss::surface ${PCL_IO_LIBRARIES} ${PCL_FILTERS_LIBRARIES})
target_include_directories(scan_cleaning PRIVATE ${PCL_INCLUDE_DIRS})

add_executable(reduce_scan reduce_scan.cpp)
target_link_libraries(reduce_scan PRIVATE pss::reduction pss::surface pss::io ${PCL_IO_LIBRARIES})
target_include_directories(reduce_scan PRIVATE ${PCL_INCLUDE_DIRS})

# The viewer demo is the only example that needs PCL's visualization (and an X server to run).
add_executable(viewer_demo viewer_demo.cpp)
target_link_libraries(viewer_demo PRIVATE pss::surface ${PCL_IO_LIBRARIES} ${PCL_VISUALIZATION_LIBRARIES})
target_include_directories(viewer_demo PRIVATE ${PCL_INCLUDE_DIRS})
