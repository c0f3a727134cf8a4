// The reference of Table III (sgflow eval failures, paper 000): which expected relations really fail
// after a sub-task, and which relations really hold that were not expected, read from the simulator's
// ground truth. It shares no code with the diff stage or the planner: plan objects are bound to the
// simulator's objects (by the world's own resolution of the actions' arguments where there was one, else
// by where they were last seen), and the simulator's identities (its object names) say where each went.
#pragma once

#include <sgflow/messages.hpp>

#include <map>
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

/// Plan name -> the simulator object the world acted on under that name (ActionResult::resolved).
using Bindings = std::map<std::string, std::string>;

/// Adds what `result` says the world resolved each plan-named argument to: a later result replaces an
/// earlier one of the same name, and drops another name bound to the same object. "table" and a
/// result the world did not resolve add nothing.
void add_bindings(const msg::ActionResult& result, Bindings& bindings);

/// The true failure report of an expectation.
/// - `acted_on`: plan objects bound by the world itself (add_bindings of the episode's results up to
///   this sub-task's). They keep that simulator object whatever perception thought of it.
/// - `before`: the simulator's scene graph when the expectation's `objects` were last seen (the state
///   of the previous validation; the start for the first). Every other plan object is bound to the
///   simulator object of its class nearest to where it was last seen there, one to one, nearest pairs
///   first, among the objects left.
/// - `after`: the simulator's scene graph the expectation is validated on. Its relations between the
///   bound objects of every pair the expectation names are compared with the expected ones.
/// A plan object with no simulator object of its class left to bind makes each expected relation it
/// takes part in a fail reason.
FailureKey true_failures(const msg::Expectation& expected, const msg::UnifiedSceneGraph& before, const msg::UnifiedSceneGraph& after,
                         const Bindings& acted_on = {});

}  // namespace sgflow::tools
