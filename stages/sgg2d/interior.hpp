// "In" versus "beside" a container, decided with the container's interior (issue 18, item 5): a verdict
// "in" of any pair classifier stands only when the subject lies within the interior's depth, from its
// floor to its rim, as the observed extents place it. The interiors are catalogue data: a palette entry's
// `interior: {floor}` (`sgflow sim palette` writes them from the simulator's cavities).
#pragma once

#include <sgflow/msg/perception.hpp>

#include <map>
#include <string>

namespace sgflow::sgg2d {

/// A container's interior: the height of its floor above the container's bottom, metres.
struct Interior {
  double floor = 0;
};

struct InteriorCheck {
  std::map<std::string, Interior> containers;  // by class name
  /// Slack of the floor test, metres: observed bottoms carry depth noise and the detector's foreground
  /// cut (the realistic profile puts a kiwi on a microwave's 2 cm floor 0.7-2.7 cm above the body's
  /// observed bottom, and one beside it -0.8-0.5 cm; stages/sgg2d/README.md).
  double floor_tolerance = 0.014;
  /// How far above the rim a subject's centre may lie (the simulator's definition of in: 2 cm).
  double above_rim = 0.02;

  /// The container classes of a palette file (its classes with an `interior:`). Throws std::runtime_error
  /// naming the file and line of a malformed entry, or when no class has one.
  static InteriorCheck load(const std::string& palette_file);
  static InteriorCheck parse(const std::string& yaml, const std::string& file_name);

  /// Whether subject a can lie in container b: b's class has an interior, a's bottom is no lower than
  /// b's floor (within floor_tolerance) and a's centre no higher than b's top plus above_rim. An object
  /// put down beside a container stands on the table, below the floor of the container's interior.
  [[nodiscard]] bool inside(const msg::Track& a, const msg::Track& b) const;
  /// A classifier's verdict for (a, b) after the check: an "in" that fails inside() becomes next_to
  /// (indices into kRelations); any other verdict is returned as it is.
  [[nodiscard]] int relation(int verdict, const msg::Track& a, const msg::Track& b) const;
  static constexpr int kNextTo = 2, kIn = 3;
};

}  // namespace sgflow::sgg2d
