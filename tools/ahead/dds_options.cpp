#include "tools/ahead/dds_options.hpp"

#include <cstdio>

namespace ahead::cli {

void add_dds_options(CLI::App* cmd, DdsCliOptions& o, bool controller, const char* default_identity) {
  if (controller) {
    cmd->add_flag("--dds", o.enabled,
                  "Publish telemetry, plans and risk reports on DDS and accept operator commands (docs/dds.md)");
    cmd->add_flag("--hold-until-start", o.hold_until_start,
                  "--dds: the robot stands until an `ahead command --start` (needs --dds-secure)");
  }
  cmd->add_option("--domain", o.domain, "DDS domain id (dds.domain_id)")->check(CLI::Range(0, 230));
  cmd->add_option("--dds-secure", o.secure_dir,
                  "DDS Security from this folder (`ahead dds-keys --out DIR`): authenticated, permitted participants "
                  "only")
      ->check(CLI::ExistingDirectory);
  cmd->add_option(
      "--identity", o.identity,
      std::string("--dds-secure: the identity (a folder of DIR) to use (default: ") + default_identity + ")");
}

std::string dds_options_error(const DdsCliOptions& o) {
  if (o.enabled) return {};
  for (const auto& [given, name] :
       {std::pair{!o.secure_dir.empty(), "--dds-secure"}, std::pair{!o.identity.empty(), "--identity"},
        std::pair{o.domain >= 0, "--domain"}, std::pair{o.hold_until_start, "--hold-until-start"}}) {
    if (given) return std::string(name) + " needs --dds";
  }
  return {};
}

void apply_dds_options(const DdsCliOptions& o, firmware::Parameters& params) {
  if (o.domain >= 0) params.dds.domain_id = static_cast<uint32_t>(o.domain);
}

firmware::dds::SecurityFiles security_files(const DdsCliOptions& o, const char* default_identity) {
  return {o.secure_dir, o.identity.empty() ? default_identity : o.identity};
}

bool ControllerDds::start(const firmware::Parameters& params, const DdsCliOptions& o, std::string& error) {
  if (o.hold_until_start && o.secure_dir.empty()) {
    error = "--hold-until-start needs --dds-secure: without DDS Security no start command is accepted";
    return false;
  }
  if (!bridge_.start(params.dds, security_files(o, "controller"), *telemetry_, *decisions_, *inbox_, error))
    return false;
  link_.telemetry = telemetry_.get();
  link_.decisions = decisions_.get();
  link_.inbox = inbox_.get();
  link_.telemetry_period_ns = params.dds.telemetry_period_ns;
  link_.hold_until_start = o.hold_until_start;
  return true;
}

void ControllerDds::finish() {
  bridge_.stop();
  const firmware::dds::BridgeCounts c = bridge_.counts();
  std::printf(
      "  DDS: %llu telemetry samples, %llu plans and risk reports published; %llu commands received, %llu refused, "
      "%llu lost (inbox full), %llu write errors; the loop dropped %llu telemetry and %llu decision records\n",
      static_cast<unsigned long long>(c.telemetry_written), static_cast<unsigned long long>(c.decisions_written),
      static_cast<unsigned long long>(c.commands_received), static_cast<unsigned long long>(c.commands_refused),
      static_cast<unsigned long long>(c.inbox_full), static_cast<unsigned long long>(c.write_errors),
      static_cast<unsigned long long>(telemetry_->dropped()), static_cast<unsigned long long>(decisions_->dropped()));
}

}  // namespace ahead::cli
