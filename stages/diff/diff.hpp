// The diff of paper 000 (Sec. III-C/D): expected relations (R_m of a sub-task, or R* at the end) against
// the relations observed in the unified scene graph G*, as sparse binary tensors over the union of
// objects and relation types. D = E - O: -1 marks a wrong result (observed, not expected), +1 a fail
// reason (expected, not observed). Only the object pairs the expectation speaks about are compared, so an
// unrelated relation elsewhere on the table is never reported as a wrong result.
//
// Plan names (class_instance) are grounded in G* by class and position: each plan object is associated
// with a node of its class by minimum total distance (the Hungarian method), the distance of a moved
// object being the smaller of its distance to where it was and to where the sub-task should have put it;
// an object with no node of its class nearby (it fell, it was pushed) takes a leftover node of its class.
#pragma once

#include <sgflow/messages.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace sgflow::diff {

struct Options {
  double max_distance = 0.25;  // metres: nodes nearer than this are preferred
  bool reassociate_far = true;  // a plan object with no node that near takes a leftover node of its class
};

/// Validates an expectation against an observed G*: the report (tensors, wrong results, fail reasons,
/// sentences, the grounded objects and the observed relations in plan names).
msg::ValidationReport validate(const msg::Expectation& expected, const msg::UnifiedSceneGraph& observed, const Options& options = {});

/// The binary relation tensor of a set of triplets over the given object and relation indices (entries
/// sorted by subject, relation, object; value 1). Names not in the lists are added to them.
msg::RelationTensor tensor_of(const std::vector<msg::Triplet>& triplets, std::vector<std::string>& objects, std::vector<std::string>& relations);

/// D = E - O over the same axes: entries +1 (in E only) and -1 (in O only).
msg::RelationTensor difference(const msg::RelationTensor& e, const msg::RelationTensor& o);

}  // namespace sgflow::diff
