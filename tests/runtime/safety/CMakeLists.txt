foreach(t braking limiter jerk_monitor state_machine safety_layer safety_config gpiod_backend
          real_motion offline_filter)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.cpp)
    anim_add_test(test_safety_${t} SANITIZE SOURCES test_${t}.cpp LIBS anim::safety anim::core
                  PkgConfig::URDFDOM Eigen3::Eigen LABELS unit)
  endif()
endforeach()
# Own executable: it replaces malloc to count allocations (tests/support/malloc_counter.hpp).
anim_add_test(test_safety_alloc SOURCES test_safety_alloc.cpp LIBS anim::safety anim::core
              PkgConfig::URDFDOM Eigen3::Eigen LABELS unit)

# The `motion safety` subcommands built into a small stand-alone copy of the CLI, so they can be
# tested without linking every module `motion` carries (torch etc.).
if(ANIM_BUILD_TESTS)
  add_executable(motion_safety_cli ${CMAKE_SOURCE_DIR}/runtime/app/motion/main.cpp
                                   ${CMAKE_SOURCE_DIR}/runtime/app/motion/cmd_safety.cpp)
  target_link_libraries(motion_safety_cli PRIVATE anim::safety anim::core CLI11::CLI11 anim_warnings)
  anim_add_test(test_safety_cli SANITIZE SOURCES test_cli.cpp LIBS anim::core LABELS integration)
  add_dependencies(test_safety_cli motion_safety_cli)
  target_compile_definitions(test_safety_cli PRIVATE
                             SAFETY_CLI="$<TARGET_FILE:motion_safety_cli>")
endif()
