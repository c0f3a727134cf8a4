// The tabletop world's state as messages: views as RgbdFrame, the ground truth as a UnifiedSceneGraph.
// Used by sim.tabletop and by the tools that run perception on rendered episodes.
#pragma once

#include "world.hpp"

#include <sgflow/messages.hpp>

namespace sgflow::tabletop {

/// One view of a sweep; with `masks`, the evaluation-only instance mask, names, classes and boxes.
msg::RgbdFrame to_frame(const View& v, const std::vector<Object>& objects, int step, int view, int views, bool masks);
/// Every object with its class and centre, and the relations among them.
msg::UnifiedSceneGraph to_truth(const TabletopWorld& w);

}  // namespace sgflow::tabletop
