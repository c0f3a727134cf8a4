// The segmenter before issue 21's speed-up, for the tests and the benchmark only (not in the stage
// library): `Segmenter::segment` must give the same output, and the benchmark prints both times.
#pragma once

#include "segment.hpp"

namespace sgflow::detector::reference {

/// detector.segment's algorithm as it was: statistics of every region recomputed on each merge pass.
[[nodiscard]] SegmentResult segment(const Palette& palette, const SegmentOptions& options, const msg::RgbdFrame& frame);

/// denoise_frame as first written (a selection over each gathered window); the faster one must equal it.
void denoise_frame(const msg::RgbdFrame& in, msg::RgbdFrame& out);

}  // namespace sgflow::detector::reference
