# A C++ program that finds the installed controller with find_package and links it.
cmake_minimum_required(VERSION 3.13)
project(consumer LANGUAGES CXX)
find_package(rtr_unicycle REQUIRED)
add_executable(consumer consumer.cpp)
set_target_properties(consumer PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(consumer PRIVATE rtr_unicycle::rtr_unicycle)
