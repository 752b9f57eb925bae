#pragma once
// The JSON Schemas motiond advertises under the names foxglove.SceneUpdate (/motion/skeleton,
// /motion/robot/scene) and foxglove.FrameTransforms (/motion/robot/transforms):
// written here from the published message definitions (docs.foxglove.dev, "SceneUpdate" and
// the types it contains), with only the fields motiond sends. Foxglove and Lichtblick pick the
// 3D panel's renderer by the schema name; the test tests/foxglove checks that every field
// declared here has the same name and type in the published schema.
#include <string>

namespace anim::foxglove {
std::string scene_update_schema();
std::string frame_transforms_schema();
}  // namespace anim::foxglove
