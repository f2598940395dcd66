// The DDS options of the commands that run the controller (`robot`, `episode
// --real-time`: --dds, --domain, --dds-secure, --hold-until-start) and of `monitor` /
// `command` (--domain, --dds-secure, --identity), and the controller's DDS session: the
// rings between the loop and the bridge thread, and the bridge.
#pragma once

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "firmware_like/dds/dds_bridge.hpp"
#include "firmware_like/parameters.hpp"
#include "firmware_like/sim_episode.hpp"

namespace ahead::cli {

struct DdsCliOptions {
  bool enabled = false;  // --dds (the controller's commands)
  int domain = -1;       // --domain: dds.domain_id (-1: the configuration's)
  std::string secure_dir;
  std::string identity;  // --identity (default: the command's role)
  bool hold_until_start = false;
};

// controller: --dds and --hold-until-start too; default_identity: the role's in dds-keys.
void add_dds_options(CLI::App* cmd, DdsCliOptions& o, bool controller, const char* default_identity);
// A controller's DDS options without --dds ("" when fine).
std::string dds_options_error(const DdsCliOptions& o);
// The parameters with --domain applied, and the security files of the options.
void apply_dds_options(const DdsCliOptions& o, firmware::Parameters& params);
firmware::dds::SecurityFiles security_files(const DdsCliOptions& o, const char* default_identity);

// The controller's side: rings, bridge, and the link the episode's loop gets.
class ControllerDds {
 public:
  // false with the reason (DDS or DDS Security refused).
  bool start(const firmware::Parameters& params, const DdsCliOptions& o, std::string& error);
  const firmware::OperatorLink* link() const { return &link_; }
  // Stops the bridge and prints its counts (one line).
  void finish();

 private:
  std::unique_ptr<firmware::TelemetryRing> telemetry_ = std::make_unique<firmware::TelemetryRing>();
  std::unique_ptr<firmware::DecisionRing> decisions_ = std::make_unique<firmware::DecisionRing>();
  std::unique_ptr<firmware::OperatorInbox> inbox_ = std::make_unique<firmware::OperatorInbox>();
  firmware::dds::ControllerBridge bridge_;
  firmware::OperatorLink link_;
};

}  // namespace ahead::cli
