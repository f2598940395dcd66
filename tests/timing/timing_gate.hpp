// The timing gate's logic, apart from running valgrind (timing_gate_main.cpp) so that it
// can be unit-tested on synthetic text: callgrind's output file -> instructions, the
// baseline file (tests/timing/baseline.txt) in and out, and the verdict against it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ahead::timing {

// The instructions (Ir) a callgrind output file counted: its "totals:" line, else its
// "summary:" line (the first event of the line; the gate collects Ir only). false with
// error set when there is neither or the number does not parse.
bool parse_callgrind_total(std::string_view callgrind_out, uint64_t& instructions, std::string& error);

// One line of the baseline file: "stage  instructions_per_tick  # how it was measured".
struct BaselineEntry {
  std::string stage;
  double instructions_per_tick = 0.0;
  std::string comment;  // without the '#'
};

// Blank lines and lines starting with '#' are skipped. false with error ("line 3: ...")
// on a malformed line or a stage listed twice.
bool parse_baseline(std::string_view text, std::vector<BaselineEntry>& out, std::string& error);
// The whole file: a header that says what it is and how to update it, then one line per entry.
std::string format_baseline(const std::vector<BaselineEntry>& entries);
// Replaces the stage's entry or appends it.
void set_baseline(std::vector<BaselineEntry>& entries, const BaselineEntry& entry);
const BaselineEntry* find_baseline(const std::vector<BaselineEntry>& entries, std::string_view stage);

enum class Verdict : uint8_t {
  kWithin,  // within +-tolerance: pass
  kSlower,  // more instructions than baseline + tolerance: fail
  kFaster,  // fewer than baseline - tolerance: pass, with a reminder to update the baseline
};

struct Judgement {
  Verdict verdict = Verdict::kWithin;
  double change_percent = 0.0;  // (measured - baseline) / baseline * 100
  std::string message;          // one or two lines for the test log
};

// measured and baseline in instructions per tick (baseline > 0); update_command: what
// rewrites the baseline when the change is intended.
Judgement judge(std::string_view stage, double measured_per_tick, double baseline_per_tick, double tolerance_percent,
                std::string_view update_command);

}  // namespace ahead::timing
