anim_add_test(test_bvh_parser SOURCES test_bvh_parser.cpp LIBS anim::skeleton LABELS unit)
anim_add_test(test_fk SOURCES test_fk.cpp LIBS anim::skeleton LABELS unit)
anim_add_test(test_humanml3d_parity SOURCES test_humanml3d_parity.cpp LIBS anim::skeleton LABELS unit)
anim_add_test(test_skeleton SOURCES test_skeleton.cpp LIBS anim::skeleton LABELS unit)
