# Adds every direct sub-folder of the current source dir that has a CMakeLists.txt, in sorted
# order, except those named in the arguments (added explicitly beforehand). Lets modules be
# added without touching a shared list (targets may reference each other in any order; CMake
# resolves them at generate time).
macro(anim_add_all_subdirectories)
  set(_anim_skip ${ARGN})
  file(GLOB _anim_children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
       ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT _anim_children)
  foreach(_c ${_anim_children})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${_c} AND EXISTS
       ${CMAKE_CURRENT_SOURCE_DIR}/${_c}/CMakeLists.txt AND NOT _c IN_LIST _anim_skip)
      add_subdirectory(${_c})
    endif()
  endforeach()
endmacro()
