anim_add_test(test_motionctl_record SANITIZE SOURCES test_motionctl_record.cpp LIBS anim::motionctl_record)
