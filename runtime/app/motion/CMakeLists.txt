# `motion`: the offline CLI. Every subcommand lives in its own cmd_<name>.cpp and registers
# itself (see command_registry.hpp), so modules add commands without editing a shared list.
file(GLOB MOTION_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(motion main.cpp ${MOTION_CMD_SOURCES})
target_link_libraries(motion PRIVATE anim_warnings CLI11::CLI11 anim::core)
# Modules that provide commands append their libraries here via motion_link_libraries.txt lines.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/motion_link_libraries.txt MOTION_LIBS REGEX "^[^#]")
foreach(l ${MOTION_LIBS})
  string(STRIP "${l}" l)
  if(l)
    target_link_libraries(motion PRIVATE ${l})
  endif()
endforeach()
target_compile_definitions(motion PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                          ANIM_SHARED_DIR="${ANIM_SHARED_DIR}")
