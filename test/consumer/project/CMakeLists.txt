cmake_minimum_required(VERSION 3.16)
# C is needed because Debian's PCL config pulls in VTK, whose MPI target needs it.
project(consumer C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(pss REQUIRED)

add_executable(app main.cpp)
target_link_libraries(app PRIVATE pss::surface pss::io)
