# A robot controller as a separate project would write it: rtmba found through find_package.
#   cmake -S examples/robot_controller -B build/robot -DCMAKE_PREFIX_PATH=<rtmba install prefix>
cmake_minimum_required(VERSION 3.22)
project(robot_controller LANGUAGES CXX)
find_package(rtmba CONFIG REQUIRED)
add_executable(robot_controller main.cpp)
target_link_libraries(robot_controller PRIVATE rtmba::rtmba)
