#pragma once
// A 5x7 bitmap font drawn for this project (one string per row, '#' = dot).
#include <array>

namespace anim::render {

// Returns the 7 rows of glyph `c`, or nullptr when there is none.
const std::array<const char*, 7>* glyph(char c);

}  // namespace anim::render
