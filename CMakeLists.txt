cmake_minimum_required(VERSION 3.20)
project(Granulate VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(GRANULATE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GRANULATE_TESTS "Build the GoogleTest suite" ON)
option(GRANULATE_WERROR "Treat warnings as errors" OFF)

# Warnings on everywhere; the project keeps them at zero.
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow=local)
if(GRANULATE_WERROR)
  add_compile_options(-Werror)
endif()
if(GRANULATE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# Release: full optimisation, but no -ffast-math: results must be reproducible and NaN checks must work.
# -fno-math-errno only drops the errno bookkeeping of sqrt (a compare and a branch after every square root
# of the contact passes); every result stays the same bits (docs/performance.md "Branch-free scans").
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno")

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(yaml-cpp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED)

configure_file(core/version.hpp.in ${CMAKE_BINARY_DIR}/generated/granulate/version.hpp @ONLY)

add_subdirectory(core)
add_subdirectory(dem)
add_subdirectory(pbm)
add_subdirectory(coupling)
add_subdirectory(app)
add_subdirectory(bench)

if(GRANULATE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
