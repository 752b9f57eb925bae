cmake_minimum_required(VERSION 3.25)
# -O2, not CMake's -O3: the figures in BENCHMARKS.md were measured at -O2, and GCC 12 at -O3
# raises false -Wrestrict warnings inside std::string's operator+ (GCC bug 105329). Set before
# project() so that it only replaces CMake's default: a -DCMAKE_CXX_FLAGS_RELEASE=... of the
# user's own wins.
if(NOT DEFINED CMAKE_CXX_FLAGS_RELEASE)
  set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "Flags used by the compiler in Release builds")
endif()
project(flowmotion VERSION 0.1.0 LANGUAGES CXX)

# Real-time streaming animation runtime: text -> FlowMDM motion -> retarget -> safety -> transports.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Release by default: with -g every object that includes LibTorch's headers carries ~20 MB of
# debug info, and a RelWithDebInfo tree (3+ GB) once filled a CI machine's disk mid-build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# Assembler output goes through pipes, not /tmp files: /tmp may be small or full.
add_compile_options(-pipe)

option(ANIM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ANIM_BUILD_BENCH "Build benchmarks in bench/" ON)
option(ANIM_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
# ON (or "address"): ASan + UBSan. "thread": ThreadSanitizer (cannot be combined with ASan).
option(ANIM_SANITIZE "Build with ASan + UBSan (ON) or ThreadSanitizer (thread)" OFF)
option(ANIM_WERROR "Treat warnings as errors" OFF)

# Paths of the shared, never-committed data; tests read from here.
set(ANIM_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "shared/ folder (data, fixtures)")
get_filename_component(ANIM_SHARED_DIR "${ANIM_SHARED_DIR}" ABSOLUTE)

add_library(anim_warnings INTERFACE)
target_compile_options(anim_warnings INTERFACE -Wall -Wextra -Wpedantic -Wnon-virtual-dtor
                       -Wcast-align -Woverloaded-virtual
                       $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                       $<$<CXX_COMPILER_ID:Clang>:-Wshadow-uncaptured-local>)
if(ANIM_WERROR)
  target_compile_options(anim_warnings INTERFACE -Werror)
endif()
if(ANIM_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(ANIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)  # target nlohmann_json::nlohmann_json
find_package(cppzmq REQUIRED)
find_package(msgpack REQUIRED CONFIG PATHS /usr/lib/x86_64-linux-gnu/cmake/msgpackc-cxx)  # target msgpackc-cxx
find_package(orocos_kdl REQUIRED)
find_package(Torch REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)

if(ANIM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# Helper: anim_add_test(NAME [SANITIZE] [TSAN] SOURCES... LIBS ... LABELS ...)
# SANITIZE: the suite links no Torch and runs in CI's ASan+UBSan job: it becomes a dependency of
# the target `anim_sanitize_suites`, which that job builds (and nothing else), and in a build
# with ANIM_SANITIZE=ON it is also one CTest test `NAME.sanitize` (the whole executable, label
# `sanitize`), which the job runs with `ctest -L sanitize`. (One test per suite, not a second
# label on the discovered cases: gtest_discover_tests splits a list of LABELS.)
# TSAN: the suite's code runs beside the real-time tick's threads (publisher statistics, status
# builder, record writers, the PUB sender) and runs in CI's ThreadSanitizer job the same way:
# target `anim_tsan_suites`, and with ANIM_SANITIZE=thread one test `NAME.tsan` (label `tsan`),
# so a new suite joins the job by its declaration instead of a list in .ci/run.
if(ANIM_BUILD_TESTS)
  add_custom_target(anim_sanitize_suites)
  add_custom_target(anim_tsan_suites)
endif()
function(anim_add_test name)
  cmake_parse_arguments(T "SANITIZE;TSAN" "" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ANIM_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main anim_warnings)
  target_compile_definitions(${name} PRIVATE ANIM_SHARED_DIR="${ANIM_SHARED_DIR}"
                                             ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             ANIM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
  if(T_SANITIZE)
    add_dependencies(anim_sanitize_suites ${name})
    if(ANIM_SANITIZE AND NOT ANIM_SANITIZE STREQUAL "thread")
      add_test(NAME ${name}.sanitize COMMAND ${name} --gtest_brief=1
               WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
      set_tests_properties(${name}.sanitize PROPERTIES LABELS sanitize)
    endif()
  endif()
  if(T_TSAN)
    add_dependencies(anim_tsan_suites ${name})
    if(ANIM_SANITIZE STREQUAL "thread")
      add_test(NAME ${name}.tsan COMMAND ${name} --gtest_brief=1
               WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
      # libzmq's internal hand-overs are suppressed (.ci/tsan.supp says why).
      set_tests_properties(${name}.tsan PROPERTIES LABELS tsan ENVIRONMENT
        "TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=${CMAKE_SOURCE_DIR}/.ci/tsan.supp")
    endif()
  endif()
endfunction()

include_directories(${CMAKE_SOURCE_DIR})
include(cmake/subdirs.cmake)

add_subdirectory(runtime)
add_subdirectory(retarget)
add_subdirectory(transports)
if(ANIM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(ANIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
