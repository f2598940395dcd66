// `ahead scenario`: scenario files without running an agent. --check validates files
// (every error names file, line and field; exit 2), --render draws one (free space,
// obstacles, doors, people's paths, route), --print shows a built-in scenario's file (a
// starting point for one's own).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sim_hal/scenario_file.hpp"
#include "sim_hal/scenarios.hpp"
#include "sim_hal/topdown.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

struct ScenarioCommandOptions {
  std::vector<std::string> check;
  std::string render;
  std::string out_png;
  std::string print;
};

int fail(const std::string& message) {
  std::fprintf(stderr, "ahead scenario: %s\n", message.c_str());
  return kExitBadInput;
}

std::string describe(const sim::Scenario& s) {
  const sim::Episode& e = s.episode;
  int walkers = 0, flow_slots = 0;
  for (const sim::WalkerGroup& g : e.walker_groups) walkers += g.count;
  for (const sim::FlowSpec& f : e.flows) flow_slots += f.max_active;
  std::string text = e.id + ": " + std::to_string(e.people.size()) + " people";
  if (walkers > 0) text += " + " + std::to_string(walkers) + " random walkers";
  if (!e.flows.empty())
    text += " + " + std::to_string(e.flows.size()) + " flows (up to " + std::to_string(flow_slots) + " at once)";
  char buf[160];
  std::snprintf(buf, sizeof buf, "; route %.1f m in %zu sub-goals; %zu low boxes, %zu doors; ", e.shortest_path_m,
                e.route.size(), e.map->low_boxes().size(), s.doors.size());
  text += buf;
  text += e.time_limit_s > 0 ? "time limit " + std::to_string(static_cast<int>(e.time_limit_s)) + " s"
                             : "time limit sim.episode_limit_s";
  return text;
}

int run_scenario_command(const ScenarioCommandOptions& o) {
  const int modes = !o.check.empty() + !o.render.empty() + !o.print.empty();
  if (modes != 1) return fail("give one of --check FILE..., --render FILE --out PNG or --print NAME");
  if (!o.print.empty()) {
    const char* text = sim::builtin_scenario_text(o.print);
    if (text == nullptr) {
      std::string error;
      sim::Episode unused;
      (void)sim::make_builtin_scenario(o.print, unused, error);  // the message lists the known names
      return fail(error);
    }
    std::fputs(text, stdout);
    return kExitOk;
  }
  std::string error;
  if (!o.check.empty()) {
    int bad = 0;
    for (const std::string& path : o.check) {
      std::vector<std::string> files;
      if (!sim::list_scenario_files(path, files, error)) {
        std::fprintf(stderr, "ahead scenario: %s\n", error.c_str());
        ++bad;
        continue;
      }
      for (const std::string& file : files) {
        sim::Scenario s;
        if (!sim::load_scenario_file(file, s, error)) {
          std::fprintf(stderr, "ahead scenario: %s\n", error.c_str());
          ++bad;
          continue;
        }
        std::printf("%s: ok (%s)\n", file.c_str(), describe(s).c_str());
      }
    }
    return bad == 0 ? kExitOk : kExitBadInput;
  }
  if (o.out_png.empty()) return fail("--render needs --out PNG");
  if (const std::string why = output_folder_error(o.out_png); !why.empty()) return fail(why);
  sim::Scenario s;
  if (!sim::load_scenario_file(o.render, s, error)) return fail(error);
  if (!sim::write_scenario_png(o.out_png, s, error)) return fail(error);
  std::printf("%s: %s\nwritten: %s\n", o.render.c_str(), describe(s).c_str(), o.out_png.c_str());
  return kExitOk;
}

}  // namespace

void add_scenario_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ScenarioCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "scenario", "Scenario files (docs/scenarios.md): validate (--check), draw (--render), show a built-in (--print)");
  cmd->add_option("--check", o->check, "Validate scenario files or folders of *.yaml; exit 2 if any is bad")
      ->take_all();
  cmd->add_option("--render", o->render, "Draw this scenario file (with --out PNG) without running an agent");
  cmd->add_option("--out", o->out_png, "--render: the PNG to write");
  cmd->add_option("--print", o->print, "Print a built-in scenario's file (ahead episode --list-scenarios)");
  cmd->callback([o, &exit_code] { exit_code = run_scenario_command(*o); });
}

}  // namespace ahead::cli
