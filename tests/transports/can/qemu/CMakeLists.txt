# Real-kernel SocketCAN test: vcan_check runs inside a qemu guest booted with a Debian kernel
# (run_vcan_qemu.sh). Skipped (exit 77) where qemu, the kernel package or busybox is missing.
if(NOT ANIM_BUILD_TESTS)
  return()
endif()
add_executable(vcan_check vcan_check.cpp)
target_link_libraries(vcan_check PRIVATE anim::can anim_warnings)
add_test(NAME vcan_qemu COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vcan_qemu.sh $<TARGET_FILE:vcan_check>)
set_tests_properties(vcan_qemu PROPERTIES LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 300)
