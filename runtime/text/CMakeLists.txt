# anim_text: tokenizer, vocabulary, command understanding and the text encoders.
add_library(anim_text STATIC stem.cpp vocabulary.cpp understanding.cpp learned_encoder.cpp
                             torchscript_encoder.cpp from_phrases.cpp)
add_library(anim::text ALIAS anim_text)
target_link_libraries(anim_text PUBLIC anim::core ${TORCH_LIBRARIES} PRIVATE anim::labels
                      anim_warnings)
target_precompile_headers(anim_text REUSE_FROM anim_torch_pch)
foreach(f stem.cpp vocabulary.cpp understanding.cpp from_phrases.cpp)
  set_source_files_properties(${f} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endforeach()
