// Articulated parts (a microwave's door) kept inside their object: detector.segment's step after the
// segmentation, for the classes whose palette entry lists `parts`.
//
// An open door is a thin slab standing out of its appliance's footprint. The segmenter either reports it
// alone (it has the appliance's colours, so it takes the appliance's class: a second, phantom instance)
// or joins it to the body (the body's bounds then reach over the table in front of it, and an object put
// down there looks "in" the appliance). Per segment of such a class, in the base frame:
//  - a segment whose points form a slab of the part's size (principal horizontal extents within the
//    part's thickness and width, height within the part's) next to a detection of its class (footprint
//    within the part's width) is the part alone: it is not reported and its state goes to that detection.
//    With no such detection near it, it stays what it was classified as (counted as an orphan);
//  - otherwise the body's footprint (the class size, plus a margin for a closed door and sensor noise) is
//    placed where it holds the most points, over yaws in 5 degree steps; when the points left outside
//    form the part's slab, the detection is recomputed from the points inside (position, bounds, depth,
//    box, pixel count) and takes the part's state.
// Nothing here names a class or a part: both come from the palette.
#pragma once

#include "segment.hpp"

namespace sgflow::detector {

struct PartsReport {
  int detached = 0;  // part-only segments removed, their state given to their object
  int split = 0;     // segments whose part was cut off the body
  int orphans = 0;   // part-shaped segments with no detection of their class near them (kept as they were)
};

/// Applies the rule above to `result`'s segments (in place; segments keep their order).
PartsReport resolve_parts(const msg::RgbdFrame& frame, const Palette& palette, SegmentResult& result);

}  // namespace sgflow::detector
