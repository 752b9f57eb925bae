anim_add_test(test_motionctl_record SANITIZE SOURCES test_motionctl_record.cpp LIBS anim::motionctl_record)
anim_add_test(test_cli_fail SANITIZE SOURCES test_cli_fail.cpp LIBS CLI11::CLI11)
