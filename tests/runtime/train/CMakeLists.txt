anim_add_test(test_train_config SOURCES test_train_config.cpp LIBS anim::train LABELS unit)
anim_add_test(test_train_session SOURCES test_train_session.cpp LIBS anim::train LABELS unit)
anim_add_test(test_speed_augment SOURCES test_speed_augment.cpp LIBS anim::train LABELS unit)
anim_add_test(test_trainer SOURCES test_trainer.cpp LIBS anim::train LABELS unit)
