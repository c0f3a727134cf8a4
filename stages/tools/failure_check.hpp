// The reference of Table III (sgflow eval failures, paper 000): which expected relations really fail
// after a sub-task, and which relations really hold that were not expected, read from the simulator's
// ground truth. It shares no code with the diff stage or the planner: plan objects are bound to the
// simulator's objects once, in the world as it was before the action, and from then on the
// simulator's own identities (its object names) say where each one went.
#pragma once

#include <sgflow/messages.hpp>

#include <set>
#include <string>

namespace sgflow::tools {

/// A failure report as a set of lines: "+s r o" for an expected relation that does not hold (a fail
/// reason), "-s r o" for a relation between objects the expectation speaks about that holds but was
/// not expected (a wrong result). A symmetric relation (next_to) is written with its two names in
/// alphabetical order. Empty: no failure.
using FailureKey = std::set<std::string>;

/// The diff stage's report in the same form, for comparison with the reference.
FailureKey failure_key(const msg::ValidationReport& report);

/// The true failure report of an expectation.
/// - `before`: the simulator's scene graph before the sub-task's action (where the plan's objects were
///   last seen: the expectation's `objects`). Each plan object is bound to the nearest simulator object
///   of its class there, one to one, nearest pairs first.
/// - `after`: the simulator's scene graph the expectation is validated on. Its relations between the
///   bound objects of every pair the expectation names are compared with the expected ones.
/// A plan object with no simulator object of its class left to bind makes each expected relation it
/// takes part in a fail reason.
FailureKey true_failures(const msg::Expectation& expected, const msg::UnifiedSceneGraph& before, const msg::UnifiedSceneGraph& after);

}  // namespace sgflow::tools
