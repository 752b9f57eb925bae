# motiond: the streaming daemon.
add_executable(motiond main.cpp sd_notify.cpp)
target_link_libraries(motiond PRIVATE anim::engine CLI11::CLI11 anim_warnings)
target_compile_definitions(motiond PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(TARGET PkgConfig::SYSTEMD)
  target_link_libraries(motiond PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(motiond PRIVATE ANIM_HAVE_SYSTEMD=1)
endif()
