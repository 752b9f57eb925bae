anim_add_test(test_bundle SOURCES test_bundle.cpp LIBS anim::generate anim::text LABELS unit)
