pkg_check_modules(LIBLO IMPORTED_TARGET liblo)
if(LIBLO_FOUND)
  # liblo (lo_server) is only the independent decoder of the tests; the sink encodes by itself.
  anim_add_test(test_vmc SANITIZE TSAN SOURCES test_vmc.cpp LIBS anim::vmc PkgConfig::LIBLO LABELS integration)
else()
  message(STATUS "liblo-dev not found: test_vmc disabled (scripts/install-deps.sh installs it)")
endif()
