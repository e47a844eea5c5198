// Step 3, annotate: a window per selected view to click the keypoints in order, on a display.
// Left click: place the current keypoint; s: skip it (not visible); u or Backspace: undo;
// + / -: zoom in / out around the last click; n or Enter: next view; q or Esc: stop (clicks so
// far are kept). Without a display, clicks.json is written by hand or by `keypose synth`.
#pragma once

#include <string>
#include <vector>

#include "labeling/clicks.h"
#include "labeling/scan_input.h"

namespace kp::label {

// Throws kp::Error when there is no display to open windows on.
void require_display();
Clicks annotate(const ScanInput& scan, const std::vector<std::string>& views, int keypoints,
                const std::vector<std::string>& keypoint_names = {});

}  // namespace kp::label
