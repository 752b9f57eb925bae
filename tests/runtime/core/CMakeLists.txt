anim_add_test(test_npy SANITIZE SOURCES test_npy.cpp LIBS anim::core)
