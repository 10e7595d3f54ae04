# A minimal outside project that uses an installed contactrod through find_package.
cmake_minimum_required(VERSION 3.20)
project(contactrod_consumer LANGUAGES CXX)
find_package(contactrod REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE contactrod::scenes)
