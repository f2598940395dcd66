#include "firmware_like/operator_commands.hpp"

namespace ahead::firmware {

const char* command_code_name(uint32_t code) {
  switch (code) {
    case static_cast<uint32_t>(CommandCode::kInstruction): return "instruction";
    case static_cast<uint32_t>(CommandCode::kStart): return "start";
    case static_cast<uint32_t>(CommandCode::kStop): return "stop";
    case static_cast<uint32_t>(CommandCode::kEstop): return "estop";
    case static_cast<uint32_t>(CommandCode::kClearFaults): return "clear-faults";
    default: return "?";
  }
}

const char* command_result_name(CommandResult result) {
  switch (result) {
    case CommandResult::kNone: return "none";
    case CommandResult::kAccepted: return "accepted";
    case CommandResult::kInsecure: return "refused: only estop is accepted without DDS Security (--dds-secure)";
    case CommandResult::kMalformed: return "refused: malformed (unknown code, or text where none belongs)";
    case CommandResult::kTooLong: return "refused: the instruction is longer than 1023 bytes";
    case CommandResult::kWrongDomain: return "refused: meant for another DDS domain";
    case CommandResult::kUnsupported: return "refused: this agent has no Brain to read an instruction";
  }
  return "?";
}

CommandResult check_command(uint8_t code, uint32_t domain_id, std::string_view text, bool secure,
                            uint32_t own_domain_id) noexcept {
  if (code < static_cast<uint8_t>(CommandCode::kInstruction) || code > static_cast<uint8_t>(CommandCode::kClearFaults))
    return CommandResult::kMalformed;
  const bool instruction = code == static_cast<uint8_t>(CommandCode::kInstruction);
  if (instruction ? text.empty() : !text.empty()) return CommandResult::kMalformed;
  if (text.size() > OperatorCommand::kMaxInstructionBytes) return CommandResult::kTooLong;
  if (domain_id != own_domain_id) return CommandResult::kWrongDomain;
  if (!secure && code != static_cast<uint8_t>(CommandCode::kEstop)) return CommandResult::kInsecure;
  return CommandResult::kAccepted;
}

void apply_command(const OperatorCommand& command, bool instructions_supported, OperatorState& state) noexcept {
  CommandResult result = command.verdict;
  if (result == CommandResult::kAccepted && command.code == static_cast<uint8_t>(CommandCode::kInstruction) &&
      !instructions_supported)
    result = CommandResult::kUnsupported;
  state.last_seq = command.seq;
  state.last_code = command.code;
  state.last_result = result;
  if (result != CommandResult::kAccepted) {
    ++state.rejected;
    return;
  }
  ++state.accepted;
  switch (static_cast<CommandCode>(command.code)) {
    case CommandCode::kInstruction:
      state.instruction = command.text;
      state.instruction_changed = true;
      break;
    case CommandCode::kStart: state.hold = false; break;
    case CommandCode::kStop: state.hold = true; break;
    case CommandCode::kEstop: state.estop = true; break;
    case CommandCode::kClearFaults:
      state.estop = false;
      state.clear_requested = true;
      break;
  }
}

}  // namespace ahead::firmware
