cmake_minimum_required(VERSION 3.16)
# ITK's CMake configuration needs the C language enabled.
project(LapNav VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LAPNAV_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)
option(LAPNAV_FUZZ_ASAN "Build the loader fuzz test against an ASan/UBSan copy of the scene library" ON)
option(LAPNAV_BUILD_BENCHMARKS "Build the benchmarks" ON)

find_program(LAPNAV_CCACHE ccache)
if(LAPNAV_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${LAPNAV_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${LAPNAV_CCACHE})
endif()

add_compile_options(-Wall -Wextra)
set(LAPNAV_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
if(LAPNAV_SANITIZE)
  add_compile_options(${LAPNAV_SANITIZER_FLAGS})
  add_link_options(${LAPNAV_SANITIZER_FLAGS})
endif()

include(cmake/LapNavDependencies.cmake)
include(cmake/LapNavTesting.cmake)

add_subdirectory(MRML)
add_subdirectory(Logic)
add_subdirectory(Modules)
add_subdirectory(Widgets)
add_subdirectory(Applications)
add_subdirectory(Testing)
