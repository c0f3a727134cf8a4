// Paper 003's own dataset (DT-Alita, github.com/forbiddenname/DT-Alita, folder Task_Re-Planning/Dataset):
// the importer into the semantic network, the annotation protocol as a general rule set, and, in files of
// their own, the simulator of the dataset's operations and the judge that checks goal predicates (data,
// stages/atomic/judge/data/dt_alita_goals.json) on its final state.
//
// The layout, per task folder `<n>_<name>_annotations/`:
//   raw_data/<scene>.txt     one object per line: name, four box numbers, x y z (m; -1 1 1 when the depth
//                            was missing), then one relation code per object of the scene (the row of an
//                            upper-triangular matrix: code k of line i relates object i to object k)
//   task_action/<scene>.txt  the instruction on the first line, then one "operation object" pair of codes
//                            per line (start start ... stop stop)
// The code vocabularies are the repository's published ones (Task_Re-Planning/Training/options.py).
#pragma once

#include "atomic.hpp"

#include <string>
#include <vector>

namespace sgflow::atomic::dt_alita {

/// options.py: object_raw_categories (the names in raw_data), predicate_categories (relation codes 0-11,
/// 0 = nothing), actions_categories and objects_categories (the codes of task_action).
const std::vector<std::string>& object_names();
const std::vector<std::string>& predicate_names();
const std::vector<std::string>& operation_names();
const std::vector<std::string>& action_object_names();

struct Object {
  std::string name;
  double box[4] = {0, 0, 0, 0};  // as written (the dataset's image box)
  double position[3] = {0, 0, 0};
  bool has_position = false;  // false for the dataset's "-1 1 1" (no depth)
};

struct SceneRecord {
  std::string id;          // the file stem ("12")
  int number = -1;         // the stem as a number (the dev/test split is by its parity)
  std::string task;        // the task folder's name ("1_clean_up_desktop_annotations")
  std::string raw_file, action_file;
  std::vector<Object> objects;
  std::vector<Triplet> relations;  // every non-zero code as <object i, predicate, object k>, as written
  std::string instruction;
  std::vector<Action> annotation;  // by the dataset's names, start and stop included
  SemanticNetwork network;         // the import (see import_network)
};

/// Reads one scene; throws std::runtime_error "FILE:LINE: what" on anything malformed (an unknown object
/// name, a relation or action code out of the vocabulary, a row with the wrong number of codes, a
/// relation of an object to itself, no instruction).
SceneRecord read_scene(const std::string& raw_file, const std::string& action_file);
/// Every scene of DIR: DIR is the Dataset folder (its `*_annotations` sub-folders) or one task folder
/// (raw_data/ and task_action/ in it). Sorted by task folder, then scene number. Throws naming the folder
/// when there is none, or the file of a raw_data scene without its task_action.
std::vector<SceneRecord> read_dataset(const std::string& dir);

/// The semantic network of a scene: per object <o, class, name>, <o, category, fruit|container|surface|
/// tool>, <o, x|y|z, metres> (when it has a position) and <o, box, "a b c d">; the relations decoded, the
/// manipulator's as the gripper's (<gripper, holding, X> for "hold", <gripper, above, X>, ...).
SemanticNetwork import_network(const SceneRecord& s);

/// The annotation protocol of the dataset as general rules over categories (never per scene; written on
/// the even-numbered scenes): the remaining actions, start and stop included, for `instruction` from the
/// network. An instruction it cannot read yields ok = false and a status naming the words.
AtomicPlan plan_protocol(const SemanticNetwork& n, const std::string& instruction);

}  // namespace sgflow::atomic::dt_alita
