// Frame ids come from file names (NNNNNN_L.png). Numbered frames must sort in capture order and
// name each frame once: ids of different widths ("9" after "10" as text) or two names of one
// number ("1" and "000001") are refused with both names and the fix.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace kp::tod {

// `ids` sorted as text; `dir` names the folder in the message. Ids that are not all digits are
// the user's own naming and only need to be distinct.
void check_frame_ids(const std::filesystem::path& dir, const std::vector<std::string>& ids);

}  // namespace kp::tod
