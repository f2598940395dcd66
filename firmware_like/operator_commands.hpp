// Operator commands (pure core; the DDS side is firmware_like/dds/, the loop's shell the
// operator stage in sim_episode.cpp): what a command may be, the check every received
// sample passes before it reaches the loop, and what the loop does with it. A command
// crosses from the DDS reader thread to the loop through OperatorInbox (wait-free);
// refused ones travel too, so that the loop counts and acknowledges every command in
// its telemetry in one order.
#pragma once

#include <cstdint>
#include <string_view>

#include "rt/fixed_string.hpp"
#include "rt/spsc_ring.hpp"

namespace ahead::firmware {

enum class CommandCode : uint8_t { kInstruction = 1, kStart = 2, kStop = 3, kEstop = 4, kClearFaults = 5 };
// "instruction", "start", "stop", "estop", "clear-faults"; "?" for another value.
const char* command_code_name(uint32_t code);

enum class CommandResult : uint8_t {
  kNone = 0,         // no command yet
  kAccepted = 1,     // applied by the loop
  kInsecure = 2,     // only e-stop is accepted without DDS Security (--dds-secure)
  kMalformed = 3,    // unknown code, or text where none belongs
  kTooLong = 4,      // an instruction past OperatorCommand::kMaxInstructionBytes
  kWrongDomain = 5,  // meant for another domain (a relayed sample)
  kUnsupported = 6,  // this controller cannot do it (an instruction to an agent without a Brain)
};
const char* command_result_name(CommandResult result);

struct OperatorCommand {
  static constexpr size_t kMaxInstructionBytes = 1023;  // hal::Mission::instruction's capacity
  uint32_t seq = 0;
  uint8_t code = 0;                                  // CommandCode, or what arrived
  CommandResult verdict = CommandResult::kAccepted;  // the reader thread's check
  rt::FixedString<kMaxInstructionBytes> text;        // the instruction (truncated when refused)
};

// The reader thread's check of a received sample. secure: DDS Security authenticated and
// authorised its writer; without it only e-stop is accepted.
CommandResult check_command(uint8_t code, uint32_t domain_id, std::string_view text, bool secure,
                            uint32_t own_domain_id) noexcept;

// The loop's hand-off: one producer (the DDS reader thread), the loop the consumer.
using OperatorInbox = rt::SpscRing<OperatorCommand, 16>;

// What the operator's commands have set, as the loop's stages read it.
struct OperatorState {
  bool estop = false;                // latched by e-stop until clear-faults
  bool hold = false;                 // stop ... start
  bool clear_requested = false;      // this tick: release a SAFE_STOP and the base's latched faults
  bool instruction_changed = false;  // this tick: a new instruction (in instruction)
  rt::FixedString<OperatorCommand::kMaxInstructionBytes> instruction;
  uint32_t last_seq = 0;
  CommandResult last_result = CommandResult::kNone;
  uint8_t last_code = 0;
  uint64_t accepted = 0;
  uint64_t rejected = 0;
};

// Applies one command to the state (the loop, one call per command popped this tick).
// instructions_supported: the agent has a Brain that reads the instruction.
void apply_command(const OperatorCommand& command, bool instructions_supported, OperatorState& state) noexcept;
// Start of a tick: the one-tick requests of the last tick are done.
inline void begin_tick(OperatorState& state) noexcept {
  state.clear_requested = false;
  state.instruction_changed = false;
}

}  // namespace ahead::firmware
