anim_add_test(test_text_tokenizer SOURCES test_text_tokenizer.cpp LIBS anim::text LABELS unit)
anim_add_test(test_text_encoder SOURCES test_text_encoder.cpp LIBS anim::text LABELS unit)
anim_add_test(test_text_phrases SOURCES test_text_phrases.cpp LIBS anim::text anim::data LABELS unit)
