#include "tests/timing/timing_gate.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace ahead::timing {

namespace {

std::string_view trim(std::string_view s) {
  const size_t begin = s.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const size_t end = s.find_last_not_of(" \t\r");
  return s.substr(begin, end - begin + 1);
}

// Calls line(text, number) for every line, numbered from 1.
template <typename Fn>
void for_each_line(std::string_view text, Fn&& line) {
  size_t number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    ++number;
    if (!line(text.substr(0, end), number)) return;
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
}

std::string format_count(double instructions) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.0f", instructions);
  return buffer;
}

}  // namespace

bool parse_callgrind_total(std::string_view callgrind_out, uint64_t& instructions, std::string& error) {
  std::string_view totals, summary;
  for_each_line(callgrind_out, [&](std::string_view line, size_t) {
    if (line.starts_with("totals:")) totals = line.substr(7);
    if (line.starts_with("summary:")) summary = line.substr(8);
    return true;
  });
  const std::string_view field = !totals.empty() ? totals : summary;
  if (field.empty()) {
    error = "no 'totals:' or 'summary:' line in the callgrind output";
    return false;
  }
  const std::string_view value = trim(field);
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), instructions);
  if (ec != std::errc() || (end != value.data() + value.size() && *end != ' ')) {
    error = "callgrind total '" + std::string(value) + "' is not a count";
    return false;
  }
  return true;
}

bool parse_baseline(std::string_view text, std::vector<BaselineEntry>& out, std::string& error) {
  out.clear();
  bool ok = true;
  for_each_line(text, [&](std::string_view raw, size_t number) {
    std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') return true;
    BaselineEntry entry;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) {
      entry.comment = std::string(trim(line.substr(hash + 1)));
      line = trim(line.substr(0, hash));
    }
    const size_t gap = line.find_first_of(" \t");
    const std::string_view count = gap == std::string_view::npos ? std::string_view{} : trim(line.substr(gap));
    entry.stage = std::string(line.substr(0, gap));
    const auto [end, ec] = std::from_chars(count.data(), count.data() + count.size(), entry.instructions_per_tick);
    if (count.empty() || ec != std::errc() || end != count.data() + count.size() ||
        !(entry.instructions_per_tick > 0.0)) {
      error = "line " + std::to_string(number) + ": expected 'STAGE INSTRUCTIONS_PER_TICK [# comment]', got '" +
              std::string(trim(raw)) + "'";
      return ok = false;
    }
    if (find_baseline(out, entry.stage) != nullptr) {
      error = "line " + std::to_string(number) + ": stage '" + entry.stage + "' listed twice";
      return ok = false;
    }
    out.push_back(std::move(entry));
    return true;
  });
  return ok;
}

std::string format_baseline(const std::vector<BaselineEntry>& entries) {
  std::string text =
      "# Callgrind instructions per tick of each RT stage (docs/timing.md), the baseline of\n"
      "# the timing gates (ctest -L timing): over +3 % fails, under -3 % asks for an update.\n"
      "# Rewritten by tools/update-timing-baseline [STAGE...]; commit it with the change.\n"
      "# stage      instructions/tick  # measured\n";
  for (const BaselineEntry& e : entries) {
    char line[256];
    std::snprintf(line, sizeof line, "%-12s %-18s", e.stage.c_str(), format_count(e.instructions_per_tick).c_str());
    text += line;
    if (!e.comment.empty()) text += " # " + e.comment;
    text += "\n";
  }
  return text;
}

void set_baseline(std::vector<BaselineEntry>& entries, const BaselineEntry& entry) {
  const auto it =
      std::find_if(entries.begin(), entries.end(), [&](const BaselineEntry& e) { return e.stage == entry.stage; });
  if (it != entries.end()) {
    *it = entry;
  } else {
    entries.push_back(entry);
  }
}

const BaselineEntry* find_baseline(const std::vector<BaselineEntry>& entries, std::string_view stage) {
  for (const BaselineEntry& e : entries) {
    if (e.stage == stage) return &e;
  }
  return nullptr;
}

Judgement judge(std::string_view stage, double measured_per_tick, double baseline_per_tick, double tolerance_percent,
                std::string_view update_command) {
  Judgement j;
  j.change_percent = (measured_per_tick - baseline_per_tick) / baseline_per_tick * 100.0;
  char head[256];
  std::snprintf(head, sizeof head,
                "timing gate %.*s: %s instructions per tick, baseline %s (%+.2f %%, limit +-%.0f %%)",
                static_cast<int>(stage.size()), stage.data(), format_count(measured_per_tick).c_str(),
                format_count(baseline_per_tick).c_str(), j.change_percent, tolerance_percent);
  j.message = head;
  const std::string update(update_command);
  if (j.change_percent > tolerance_percent) {
    j.verdict = Verdict::kSlower;
    j.message += "\n  FAILED: slower than the baseline. If the change is intended, update the baseline:\n    " + update;
  } else if (j.change_percent < -tolerance_percent) {
    j.verdict = Verdict::kFaster;
    j.message += "\n  passed, faster than the baseline: update it so that the gain is kept:\n    " + update;
  } else {
    j.message += ": passed";
  }
  return j;
}

}  // namespace ahead::timing
