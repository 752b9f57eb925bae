#pragma once
// A small hand-written vocabulary shaped like the phrase generator's (actions with a verb and
// distinguishing words, styles, synonyms), so text tests do not depend on the data module.
#include "runtime/text/vocabulary.hpp"

namespace anim::text::testing {

inline Vocabulary small_vocabulary() {
  Vocabulary v;
  const char* phrases[] = {"a person walks forward",          "walking forward",
                           "a person waves their right hand", "waving their left hand",
                           "a person waves both hands",       "a person bows",
                           "a person runs forward",           "walk happily",
                           "an elderly person walks",         "a person turns left while walking",
                           "a person raises their right hand"};
  for (const char* p : phrases) v.add_words_of(p);
  (void)v.add_action("walk", "walk", {});
  (void)v.add_action("turn left", "turn", {"left"});
  (void)v.add_action("wave right hand", "wave", {"right", "hand"});
  (void)v.add_action("wave left hand", "wave", {"left", "hand"});
  (void)v.add_action("wave both hands", "wave", {"both", "hands"});
  (void)v.add_action("raise right hand", "raise", {"right", "hand"});
  (void)v.add_action("bow", "bow", {});
  (void)v.add_action("run", "run", {});
  (void)v.add_style("happy", {"happy"});
  (void)v.add_style("elderly", {"elderly"});
  (void)v.add_trigger("stroll", "walk");
  (void)v.add_trigger("say goodbye", "wave right hand");
  (void)v.add_trigger("old", "elderly");
  (void)v.add_trigger("wave", "wave right hand");  // abbreviation: only when ambiguous
  return v;
}

}  // namespace anim::text::testing
