#include "keypose/data/frame_ids.h"

#include <algorithm>
#include <cctype>
#include <map>

#include "core/error.h"

namespace kp::tod {

void check_frame_ids(const std::filesystem::path& dir, const std::vector<std::string>& ids) {
  const auto numeric = [](const std::string& id) {
    return !id.empty() && std::all_of(id.begin(), id.end(), [](unsigned char c) { return std::isdigit(c); });
  };
  std::map<std::string, std::string> by_number;  // number without leading zeros -> first id
  const std::string* width_of = nullptr;
  for (const auto& id : ids) {
    if (!numeric(id)) continue;
    std::string number = id.substr(std::min(id.find_first_not_of('0'), id.size() - 1));
    const auto [it, fresh] = by_number.emplace(number, id);
    KP_REQUIRE(fresh, dir.string(), ": frames ", it->second, " and ", id,
               " are the same frame number; keep one of them (every frame needs one name, NNNNNN_L.png)");
    if (!width_of) width_of = &id;
    KP_REQUIRE(id.size() == width_of->size(), dir.string(), ": frame ids ", *width_of, " and ", id,
               " have different widths, so they sort out of capture order; zero-pad every id to one width (",
               std::string(std::max(width_of->size(), id.size()) - std::min(width_of->size(), id.size()), '0'),
               width_of->size() < id.size() ? *width_of : id, ")");
  }
}

}  // namespace kp::tod
