// The closed-loop evaluations' judge (sgflow eval replan, Table I of paper 000): the world's final ground
// truth against the scene file's goal. It shares no code with the planner or the diff stage.
#pragma once

#include "scene.hpp"

#include <sgflow/messages.hpp>

namespace sgflow::tools {

/// Whether `truth` (the simulator's scene graph) holds every relation of `scene.task.goal`, up to
/// renaming objects of one class ("each red block on a blue block" is done whichever red is on
/// whichever blue). An empty goal holds.
bool goal_done(const tabletop::Scene& scene, const msg::UnifiedSceneGraph& truth);

}  // namespace sgflow::tools
