// The teach map as the FarmSceneGraph message and back, and repeat results as messages.
#pragma once

#include "repeat.hpp"

#include <sgflow/messages.hpp>

namespace sgflow::vtr {

msg::Pose2 to_msg(const Pose2& p);
Pose2 from_msg(const msg::Pose2& p);

/// `world` names the simulated world the map was taught in (see world_name).
msg::FarmSceneGraph to_msg(const Map& map, const std::string& world);
/// Throws std::invalid_argument when the message is inconsistent (an edge or plant naming a keyframe
/// that is not there, a line without plants ...), naming what.
Map from_msg(const msg::FarmSceneGraph& graph);

/// "farm seed=S lines=4,3 spacing=1.5 length=12": what a repeat checks before driving the same world.
std::string world_name(const FarmOptions& o);

}  // namespace sgflow::vtr
