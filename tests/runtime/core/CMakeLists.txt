anim_add_test(test_npy SANITIZE SOURCES test_npy.cpp LIBS anim::core)
anim_add_test(test_core_helpers SANITIZE SOURCES test_core_helpers.cpp LIBS anim::core)
