#pragma once
// A small hand-written BVH whose world positions are easy to compute by hand (see test_fk.cpp).
#include <string>

namespace anim::test {

inline const char* kTinyBvh =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Chest\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    JOINT Arm\n"
    "    {\n"
    "      OFFSET 5 0 0\n"
    "      CHANNELS 3 Xrotation Yrotation Zrotation\n"
    "      End Site\n"
    "      {\n"
    "        OFFSET 0 3 0\n"
    "      }\n"
    "    }\n"
    "  }\n"
    "  JOINT Tail\n"
    "  {\n"
    "    OFFSET 0 -4 0\n"
    "    CHANNELS 3 Xposition Yposition Zposition\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 3\n"
    "Frame Time: 0.0333333\n"
    "100 200 300 0 0 0  0 0 0  0 0 0  0 -4 0\n"
    "0 0 0 90 0 0  0 0 90  0 0 0  1 -4 0\n"
    "0 0 0 90 90 0  0 0 0  0 0 0  0 -4 2\n";

}  // namespace anim::test
