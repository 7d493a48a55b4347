# A project that uses the installed rcgain package (tests/package_check.sh builds it).
cmake_minimum_required(VERSION 3.20)
project(rcgain_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(rcgain REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE rcgain::rcgain)
