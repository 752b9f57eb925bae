anim_add_test(test_npy SOURCES test_npy.cpp LIBS anim::core)
