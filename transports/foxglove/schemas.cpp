#include "transports/foxglove/schemas.hpp"

#include <nlohmann/json.hpp>

namespace anim::foxglove {
namespace {

using json = nlohmann::json;

json typed(const char* type, const char* description) {
  return {{"type", type}, {"description", description}};
}

json object(const char* title, const char* description, json properties) {
  return {{"title", title},
          {"description", description},
          {"type", "object"},
          {"properties", std::move(properties)}};
}

json array_of(json items, const char* description) {
  return {{"type", "array"}, {"description", description}, {"items", std::move(items)}};
}

json time_type(const char* title, const char* description) {
  return object(title, description,
                {{"sec", typed("integer", "whole seconds")},
                 {"nsec",
                  {{"type", "integer"},
                   {"minimum", 0},
                   {"maximum", 999999999},
                   {"description", "nanoseconds past sec"}}}});
}

json xyz(const char* title, const char* what) {
  return object(
      title, what,
      {{"x", typed("number", "x")}, {"y", typed("number", "y")}, {"z", typed("number", "z")}});
}

json pose() {
  return object("foxglove.Pose", "position and orientation of a primitive in its entity's frame",
                {{"position", xyz("foxglove.Vector3", "position [m]")},
                 {"orientation", object("foxglove.Quaternion", "rotation (identity: 0, 0, 0, 1)",
                                        {{"x", typed("number", "x")},
                                         {"y", typed("number", "y")},
                                         {"z", typed("number", "z")},
                                         {"w", typed("number", "w")}})}});
}

json color() {
  return object("foxglove.Color", "RGBA colour, each channel in [0, 1]",
                {{"r", typed("number", "red")},
                 {"g", typed("number", "green")},
                 {"b", typed("number", "blue")},
                 {"a", typed("number", "alpha (1: opaque)")}});
}

json unused(const char* what) { return array_of(json{{"type", "object"}}, what); }

}  // namespace

std::string frame_transforms_schema() {
  const json tf =
      object("foxglove.FrameTransform", "one URDF link relative to its parent link",
             {{"timestamp", time_type("time", "the pose's CLOCK_REALTIME time")},
              {"parent_frame_id",
               typed("string", "parent frame (the URDF parent link, robot_world, motion)")},
              {"child_frame_id", typed("string", "child frame (the URDF link name)")},
              {"translation", xyz("foxglove.Vector3", "child origin in the parent frame [m]")},
              {"rotation", object("foxglove.Quaternion", "child orientation in the parent frame",
                                  {{"x", typed("number", "x")},
                                   {"y", typed("number", "y")},
                                   {"z", typed("number", "z")},
                                   {"w", typed("number", "w")}})}});
  return object("foxglove.FrameTransforms",
                "motiond's robot: forward kinematics of the published joint positions",
                {{"transforms", array_of(tf, "motion -> robot_world -> base link -> links")}})
      .dump();
}

std::string scene_update_schema() {
  const json sphere = object("foxglove.SpherePrimitive", "one joint",
                             {{"pose", pose()},
                              {"size", xyz("foxglove.Vector3", "diameters along x, y, z [m]")},
                              {"color", color()}});
  const json line = object(
      "foxglove.LinePrimitive", "the bones, one segment per parent-child pair",
      {{"type",
        {{"type", "integer"},
         {"description", "0 line strip, 1 line loop, 2 line list (motiond sends 2)"},
         {"enum", {0, 1, 2}}}},
       {"pose", pose()},
       {"thickness", typed("number", "line width [m] (or px when scale_invariant)")},
       {"scale_invariant", typed("boolean", "thickness in screen pixels")},
       {"points", array_of(xyz("foxglove.Point3", "a point [m]"), "segment end points")},
       {"color", color()},
       {"colors", array_of(color(), "per-point colours (empty: color)")},
       {"indices", array_of(typed("integer", "index into points"), "(empty: points in order)")}});
  const json text = object("foxglove.TextPrimitive", "the segment text above the head",
                           {{"pose", pose()},
                            {"billboard", typed("boolean", "always faces the camera")},
                            {"font_size", typed("number", "height [m] (or px)")},
                            {"scale_invariant", typed("boolean", "font_size in screen pixels")},
                            {"color", color()},
                            {"text", typed("string", "the text")}});
  const json kv = object("foxglove.KeyValuePair", "one metadata entry",
                         {{"key", typed("string", "key")}, {"value", typed("string", "value")}});
  const json entity = object(
      "foxglove.SceneEntity",
      "the skeleton (entity id \"human\") or the robot (\"robot\"), replaced by each update",
      {{"timestamp", time_type("time", "the pose's CLOCK_REALTIME time")},
       {"frame_id",
        typed("string", "frame of the primitives (\"motion\" or \"robot_world\", z up)")},
       {"id", typed("string", "entity id; an update with the same id replaces it")},
       {"lifetime", time_type("duration", "how long it stays without an update (0: forever)")},
       {"frame_locked", typed("boolean", "follows its frame when the frame moves")},
       {"metadata", array_of(kv, "seq, segment_id (and frame or robot) of the pose, as strings")},
       {"arrows", unused("not sent by motiond (always empty)")},
       {"cubes", unused("not sent by motiond (always empty)")},
       {"spheres", array_of(sphere, "one per joint (skeleton) or link origin (robot)")},
       {"cylinders", unused("not sent by motiond (always empty)")},
       {"lines", array_of(line, "the bones (robot: each link to its parent)")},
       {"triangles", unused("not sent by motiond (always empty)")},
       {"texts", array_of(text, "the segment text")},
       {"models", unused("not sent by motiond (always empty)")}});
  const json deletion =
      object("foxglove.SceneEntityDeletion", "removal of entities (motiond sends none)",
             {{"timestamp", time_type("time", "when")},
              {"type", typed("integer", "0: the entity with this id, 1: all")},
              {"id", typed("string", "entity id")}});
  return object(
             "foxglove.SceneUpdate",
             "motiond's skeleton or robot: entity updates for the 3D panel (fields motiond sends)",
             {{"deletions", array_of(deletion, "entities to remove (none)")},
              {"entities", array_of(entity, "entities to add or replace")}})
      .dump();
}

}  // namespace anim::foxglove
