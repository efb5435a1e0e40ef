// AX-18A bus emulator on a pty (behaviour per the ROBOTIS e-Manual and PROTOCOLS.md).
#include "drivers/dynamixel/emulator.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "drivers/dynamixel/ax18a.h"
#include "drivers/dynamixel/protocol1.h"

namespace armplan::dynamixel {
namespace {

constexpr double kTicksPerSecondPerRpm = 360.0 / 60.0 / ax18a::kDegPerTick;
// A servo drops a half-received packet after this much silence (PROTOCOLS.md).
constexpr double kInterByteTimeoutS = 0.1;
constexpr double kMaxPlantStepS = 0.001;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Sleeps until an absolute steady-clock time; the last 50 us are spun because a timer wake-up
// is coarser than a byte at 1 Mbps.
void SleepUntil(double t_s) {
  const double coarse = t_s - 50e-6;
  if (coarse > Now()) {
    const auto target = std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(coarse)));
    timespec ts;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(target.time_since_epoch());
    ts.tv_sec = static_cast<time_t>(ns.count() / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(ns.count() % 1'000'000'000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  while (Now() < t_s) {
  }
}

int Get(const std::vector<uint8_t>& table, int address, int size) {
  return size == 2 ? table[address] | (table[address + 1] << 8) : table[address];
}
void Put(std::vector<uint8_t>& table, int address, int size, int value) {
  table[address] = static_cast<uint8_t>(value & 0xFF);
  if (size == 2) table[address + 1] = static_cast<uint8_t>((value >> 8) & 0xFF);
}

std::vector<uint8_t> FactoryTable(int id, int position_ticks, int return_delay_code) {
  std::vector<uint8_t> table(ax18a::kControlTableBytes, 0);
  for (const ax18a::Field& f : ax18a::ControlTable()) Put(table, f.address, f.size_bytes, f.default_value);
  Put(table, 3, 1, id);
  Put(table, 5, 1, return_delay_code);
  Put(table, 30, 2, position_ticks);  // goal = where the horn is, so torque-on does not jump
  Put(table, 36, 2, position_ticks);
  return table;
}

}  // namespace

PlantState FirstOrderPlant::Step(const PlantCommand& command, double dt_s) {
  const double external = external_ ? external_(state_.position_ticks) : 0.0;
  const double capacity = command.torque_enabled ? command.torque_limit / 1023.0 : 0.0;
  if (capacity <= 0) {
    state_.speed_ticks_per_s = 0;
    state_.load_fraction = 0;
    return state_;
  }
  const double rpm = command.moving_speed == 0
                         ? ax18a::kNoLoadSpeedRpm
                         : std::min(ax18a::kNoLoadSpeedRpm,
                                    (command.moving_speed & 0x3FF) * ax18a::kRpmPerSpeedUnit);
  const double v_max = rpm * kTicksPerSecondPerRpm;
  double v = std::clamp((command.goal_position_ticks - state_.position_ticks) / time_constant_s_,
                        -v_max, v_max);
  // The motor holds the external torque up to its limit; moving against a larger one stalls.
  state_.load_fraction = std::clamp(-external, -capacity, capacity);
  if (v * external < 0 && std::abs(external) >= capacity) v = 0;
  state_.position_ticks = std::clamp(state_.position_ticks + v * dt_s, 0.0, 1023.0);
  state_.speed_ticks_per_s = v;
  return state_;
}

struct Emulator::Servo {
  std::vector<uint8_t> table;
  std::unique_ptr<Plant> plant;
  std::vector<uint8_t> registered_write;  // address then data, from REG_WRITE
  uint8_t condition_bits = 0;             // overload / overheating / input voltage
  int drop_replies = 0;
  int corrupt_replies = 0;
  int delayed_replies = 0;
  double delay_s = 0;
  bool connected = true;

  int id() const { return table[3]; }
  int status_return_level() const { return table[16]; }

  // Checks and applies a write of data at address; returns the error bits it earned. Refuses
  // the whole write if any byte is read-only/unused, locked, out of range or past an angle limit.
  uint8_t Write(int address, const std::vector<uint8_t>& data, bool apply) {
    const int end = address + static_cast<int>(data.size());
    if (data.empty() || end > ax18a::kControlTableBytes) return error_bit::kRange;
    const bool locked = table[47] != 0;
    std::vector<uint8_t> next = table;
    for (int a = address; a < end; ++a) {
      const ax18a::Field* f = nullptr;
      for (const ax18a::Field& g : ax18a::ControlTable()) {
        if (a >= g.address && a < g.address + g.size_bytes) f = &g;
      }
      if (f == nullptr || f->access == ax18a::Access::kReadOnly) return error_bit::kRange;
      // Lock: only torque enable .. torque limit (24-35) stay writable until power-off.
      if (locked && (a < 24 || a > 35)) return error_bit::kRange;
      next[a] = data[a - address];
    }
    for (const ax18a::Field& f : ax18a::ControlTable()) {
      if (f.address + f.size_bytes <= address || f.address >= end) continue;
      const int v = Get(next, f.address, f.size_bytes);
      if (v < f.min_value || v > f.max_value) return error_bit::kRange;
    }
    const int cw = Get(next, 6, 2), ccw = Get(next, 8, 2), goal = Get(next, 30, 2);
    const bool wheel_mode = cw == 0 && ccw == 0;
    if (address <= 31 && end > 30 && !wheel_mode && (goal < cw || goal > ccw)) {
      return error_bit::kAngleLimit;
    }
    if (!wheel_mode && (Get(next, 32, 2) > 1023) && address <= 33 && end > 32) {
      return error_bit::kRange;  // bit 10 of moving speed is the wheel-mode direction only
    }
    if (apply) table = std::move(next);
    return 0;
  }

  PlantCommand Command() const {
    PlantCommand c;
    c.goal_position_ticks = Get(table, 30, 2);
    c.moving_speed = Get(table, 32, 2);
    c.torque_limit = Get(table, 34, 2);
    c.torque_enabled = table[24] != 0;
    c.cw_compliance_margin = table[26];
    c.ccw_compliance_margin = table[27];
    c.cw_compliance_slope = table[28];
    c.ccw_compliance_slope = table[29];
    return c;
  }

  void Publish(const PlantState& s) {
    const int position = static_cast<int>(std::lround(std::clamp(s.position_ticks, 0.0, 1023.0)));
    Put(table, 36, 2, position);
    const double speed_units =
        s.speed_ticks_per_s / kTicksPerSecondPerRpm / ax18a::kRpmPerSpeedUnit;
    Put(table, 38, 2, ax18a::EncodeSigned(static_cast<int>(std::lround(speed_units))));
    Put(table, 40, 2, ax18a::EncodeSigned(static_cast<int>(std::lround(s.load_fraction * 1023))));
    Put(table, 42, 1, static_cast<int>(std::lround(std::clamp(s.voltage_v * 10, 0.0, 255.0))));
    Put(table, 43, 1, static_cast<int>(std::lround(std::clamp(s.temperature_c, 0.0, 255.0))));
    const int goal = Get(table, 30, 2);
    table[46] = (table[24] != 0 && std::abs(goal - s.position_ticks) > 0.5) ? 1 : 0;
  }

  // Error bits that describe the servo's condition, reported in every status packet.
  uint8_t ConditionBits() const {
    uint8_t bits = condition_bits;
    if (table[43] > table[11]) bits |= error_bit::kOverheating;
    if (table[42] < table[12] || table[42] > table[13]) bits |= error_bit::kInputVoltage;
    return bits;
  }

  // What the servo makes of one instruction packet.
  struct Outcome {
    uint8_t error = 0;                  // error bits of the instruction (not the condition's)
    std::vector<uint8_t> reply_params;  // READ's data
    bool reply = false;                 // whether a status packet goes back (unless broadcast)
    bool factory_reset = false;         // applied after the reply is made
  };
  // A packet with a good checksum; broadcast: sent to ID 254.
  Outcome Execute(uint8_t instruction, const std::vector<uint8_t>& params, bool broadcast);
  // READ address length.
  void Read(const std::vector<uint8_t>& params, Outcome* out) const;
  // SYNC_WRITE address length (id data...)...: writes this servo's chunk; malformed is ignored.
  void SyncWrite(const std::vector<uint8_t>& params);
  // The status packet to packet_id, after the faults a test injected (delay, corruption, drop).
  void QueueReply(int packet_id, const Outcome& outcome, std::vector<std::vector<uint8_t>>& replies,
                  std::vector<double>& reply_delays_s);
};

Emulator::Servo::Outcome Emulator::Servo::Execute(uint8_t instruction,
                                                  const std::vector<uint8_t>& params,
                                                  bool broadcast) {
  Outcome out;
  out.reply = status_return_level() >= 2;
  switch (static_cast<Instruction>(instruction)) {
    case Instruction::kPing:
      out.reply = true;  // answered at every status return level
      break;
    case Instruction::kRead:
      out.reply = status_return_level() >= 1;
      Read(params, &out);
      break;
    case Instruction::kWrite:
      if (params.size() < 2) {
        out.error = error_bit::kInstruction;
        break;
      }
      out.error = Write(params[0], {params.begin() + 1, params.end()}, true);
      break;
    case Instruction::kRegWrite:
      if (params.size() < 2) {
        out.error = error_bit::kInstruction;
        break;
      }
      out.error = Write(params[0], {params.begin() + 1, params.end()}, false);
      if (out.error == 0) {
        registered_write = params;
        table[44] = 1;
      }
      break;
    case Instruction::kAction:
      if (table[44] != 0) {
        const std::vector<uint8_t>& w = registered_write;
        out.error = Write(w[0], {w.begin() + 1, w.end()}, true);
        registered_write.clear();
        table[44] = 0;
      }
      break;
    case Instruction::kFactoryReset:
      out.factory_reset = true;
      break;
    case Instruction::kSyncWrite:
      out.reply = false;  // only ever broadcast
      if (broadcast) SyncWrite(params);
      break;
    case Instruction::kBulkRead:  // MX only: an AX does not know it
    default:
      out.error = error_bit::kInstruction;
      break;
  }
  return out;
}

void Emulator::Servo::Read(const std::vector<uint8_t>& params, Outcome* out) const {
  if (params.size() != 2) {
    out->error = error_bit::kInstruction;
    return;
  }
  const int address = params[0], length = params[1];
  if (length == 0 || address + length > ax18a::kControlTableBytes) {
    out->error = error_bit::kRange;
    return;
  }
  out->reply_params.assign(table.begin() + address, table.begin() + address + length);
}

void Emulator::Servo::SyncWrite(const std::vector<uint8_t>& params) {
  if (params.size() < 2) return;
  const std::size_t chunk = params[1] + 1u;
  if (params[1] == 0 || (params.size() - 2) % chunk != 0) return;  // malformed: ignored
  for (std::size_t at = 2; at < params.size(); at += chunk) {
    if (params[at] != id()) continue;
    Write(params[0],
          {params.begin() + static_cast<std::ptrdiff_t>(at + 1),
           params.begin() + static_cast<std::ptrdiff_t>(at + chunk)},
          true);
  }
}

void Emulator::Servo::QueueReply(int packet_id, const Outcome& outcome,
                                 std::vector<std::vector<uint8_t>>& replies,
                                 std::vector<double>& reply_delays_s) {
  const uint8_t status_error = static_cast<uint8_t>(outcome.error | ConditionBits());
  std::vector<uint8_t> packet =
      EncodeStatus(static_cast<uint8_t>(packet_id), status_error, outcome.reply_params);
  double reply_delay_s = 2e-6 * table[5];  // the return delay, 2 us per unit
  if (delayed_replies > 0) {
    --delayed_replies;
    reply_delay_s += delay_s;
  }
  if (corrupt_replies > 0) {
    --corrupt_replies;
    packet.back() ^= 0x5A;
  }
  if (drop_replies > 0) {
    --drop_replies;
  } else {
    replies.push_back(std::move(packet));
    reply_delays_s.push_back(reply_delay_s);
  }
}

StatusOr<std::unique_ptr<Emulator>> Emulator::Start(const EmulatorOptions& options) {
  std::unique_ptr<Emulator> emu(new Emulator());
  emu->options_ = options;
  for (int id : options.ids) {
    if (id < 0 || id > kMaxId) {
      return InvalidArgumentError("servo ID: expected 0..253, got " + std::to_string(id));
    }
    auto servo = std::make_unique<Servo>();
    servo->table = FactoryTable(id, 512, options.return_delay_code);
    servo->plant = std::make_unique<FirstOrderPlant>(512);
    emu->servos_.push_back(std::move(servo));
  }
  termios raw;
  std::memset(&raw, 0, sizeof raw);
  cfmakeraw(&raw);
  cfsetspeed(&raw, B1000000);
  char name[256];
  if (openpty(&emu->master_fd_, &emu->slave_fd_, name, &raw, nullptr) != 0) {
    return UnavailableError(std::string("openpty: ") + std::strerror(errno));
  }
  emu->slave_path_ = name;
  fcntl(emu->master_fd_, F_SETFL, fcntl(emu->master_fd_, F_GETFL) | O_NONBLOCK);
  fcntl(emu->master_fd_, F_SETFD, FD_CLOEXEC);
  fcntl(emu->slave_fd_, F_SETFD, FD_CLOEXEC);
  if (pipe2(emu->wake_pipe_, O_CLOEXEC | O_NONBLOCK) != 0) {
    return UnavailableError(std::string("pipe: ") + std::strerror(errno));
  }
  emu->last_step_s_ = Now();
  emu->running_ = true;
  emu->thread_ = std::thread([e = emu.get()] { e->Serve(); });
  return emu;
}

Emulator::~Emulator() {
  if (running_.exchange(false)) {
    const char c = 'x';
    [[maybe_unused]] const ssize_t n = ::write(wake_pipe_[1], &c, 1);
  }
  if (thread_.joinable()) thread_.join();
  for (int fd : {master_fd_, slave_fd_, wake_pipe_[0], wake_pipe_[1]}) {
    if (fd >= 0) ::close(fd);
  }
  if (!link_path_.empty()) ::unlink(link_path_.c_str());
}

Status Emulator::Link(const std::string& link_path) {
  struct stat st;
  if (::lstat(link_path.c_str(), &st) == 0) {
    if (!S_ISLNK(st.st_mode)) {
      return FailedPreconditionError(link_path + " exists and is not a symlink; not replacing it");
    }
    ::unlink(link_path.c_str());
  }
  if (::symlink(slave_path_.c_str(), link_path.c_str()) != 0) {
    return UnavailableError("symlink " + link_path + " -> " + slave_path_ + ": " +
                            std::strerror(errno));
  }
  link_path_ = link_path;
  return OkStatus();
}

Emulator::Servo* Emulator::FindLocked(int id) {
  for (auto& s : servos_) {
    if (s->id() == id) return s.get();
  }
  return nullptr;
}

namespace {
Status NoServo(int id) { return NotFoundError("no emulated servo has ID " + std::to_string(id)); }
}  // namespace

Status Emulator::DropReplies(int id, int count) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->drop_replies = count;
  return OkStatus();
}

Status Emulator::DelayReplies(int id, int count, double delay_s) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->delayed_replies = count;
  s->delay_s = delay_s;
  return OkStatus();
}

Status Emulator::CorruptReplyChecksums(int id, int count) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->corrupt_replies = count;
  return OkStatus();
}

Status Emulator::SetAlarm(int id, uint8_t condition_bits) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->condition_bits = condition_bits & kAlarmBits;
  return OkStatus();
}

Status Emulator::SetConnected(int id, bool connected) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->connected = connected;
  return OkStatus();
}

Status Emulator::SetPlant(int id, std::unique_ptr<Plant> plant) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  s->plant = std::move(plant);
  return OkStatus();
}

Status Emulator::WithPlant(int id, const std::function<void(Plant&)>& fn) {
  std::lock_guard lock(mutex_);
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  fn(*s->plant);
  return OkStatus();
}

StatusOr<std::vector<uint8_t>> Emulator::ControlTable(int id) {
  std::lock_guard lock(mutex_);
  StepPlantsLocked(Now());
  Servo* s = FindLocked(id);
  if (!s) return NoServo(id);
  return s->table;
}

std::map<uint8_t, int> Emulator::InstructionCounts() {
  std::lock_guard lock(mutex_);
  return instruction_counts_;
}

int Emulator::BadChecksumCount() {
  std::lock_guard lock(mutex_);
  return bad_checksums_;
}

void Emulator::StepPlantsLocked(double now_s) {
  double dt = now_s - last_step_s_;
  if (dt <= 0) return;
  last_step_s_ = now_s;
  dt = std::min(dt, 1.0);  // after a long idle the servos have long settled
  for (auto& s : servos_) {
    const PlantCommand command = s->Command();
    PlantState state = s->plant->State();
    for (double left = dt; left > 0; left -= kMaxPlantStepS) {
      state = s->plant->Step(command, std::min(left, kMaxPlantStepS));
    }
    s->Publish(state);
    // Alarm shutdown: a condition named in register 18 drops the torque limit to 0.
    const uint8_t bits = s->ConditionBits();
    if (bits & s->table[18]) Put(s->table, 34, 2, 0);
  }
}

void Emulator::HandlePacketLocked(int id, uint8_t instruction, const std::vector<uint8_t>& params,
                                  bool bad_checksum, std::vector<std::vector<uint8_t>>& replies,
                                  std::vector<double>& reply_delays_s) {
  const bool broadcast = id == kBroadcastId;
  std::vector<Servo*> targets;
  if (broadcast) {
    for (auto& s : servos_) {
      if (s->connected) targets.push_back(s.get());
    }
  } else if (Servo* s = FindLocked(id); s != nullptr && s->connected) {
    targets.push_back(s);
  }

  for (Servo* s : targets) {
    Servo::Outcome outcome;
    if (bad_checksum) {
      outcome.error = error_bit::kChecksum;
      outcome.reply = s->status_return_level() >= 2;
    } else {
      outcome = s->Execute(instruction, params, broadcast);
    }
    if (!broadcast && outcome.reply) s->QueueReply(id, outcome, replies, reply_delays_s);
    if (outcome.factory_reset) {
      s->table = FactoryTable(1, Get(s->table, 36, 2), 250);
      s->registered_write.clear();
    }
  }
}

void Emulator::Serve() {
  prctl(PR_SET_TIMERSLACK, 1UL);  // microsecond wake-ups for byte timing
  const double byte_time_s = 10.0 / options_.baud_bps;
  PacketParser parser;
  double wire_free_s = 0;   // when the simulated wire finishes the bytes so far
  double last_rx_s = 0;
  std::vector<uint8_t> buffer(512);
  while (running_) {
    pollfd fds[2] = {{master_fd_, POLLIN, 0}, {wake_pipe_[0], POLLIN, 0}};
    const int r = ::poll(fds, 2, 100);
    if (r <= 0) continue;
    if (fds[1].revents & POLLIN) break;
    const ssize_t n = ::read(master_fd_, buffer.data(), buffer.size());
    if (n <= 0) continue;
    const double now = Now();
    if (now - last_rx_s > kInterByteTimeoutS) parser.Reset();
    last_rx_s = now;
    parser.Feed(std::span<const uint8_t>(buffer.data(), static_cast<std::size_t>(n)));
    if (options_.baud_timing) wire_free_s = std::max(wire_free_s, now) + n * byte_time_s;

    std::vector<std::vector<uint8_t>> replies;
    std::vector<double> delays_s;
    {
      std::lock_guard lock(mutex_);
      while (std::optional<ParseEvent> e = parser.Next()) {
        const bool bad = e->kind == ParseEvent::Kind::kBadChecksum;
        if (bad) {
          ++bad_checksums_;
        } else {
          ++instruction_counts_[e->packet.code];
        }
        // Only a well-framed packet to a known servo gets a checksum-error reply; noise that
        // merely starts with FF FF must not produce traffic.
        if (bad && (e->packet.id == kBroadcastId || FindLocked(e->packet.id) == nullptr)) continue;
        StepPlantsLocked(Now());
        HandlePacketLocked(e->packet.id, e->packet.code, e->packet.params, bad, replies, delays_s);
        for (auto& s : servos_) s->plant->OnCommand(s->Command());
      }
    }
    for (std::size_t i = 0; i < replies.size(); ++i) {
      const double start_s = std::max(options_.baud_timing ? wire_free_s : Now(), Now()) + delays_s[i];
      double done_s = start_s;
      if (options_.baud_timing) {
        done_s = start_s + replies[i].size() * byte_time_s;
        wire_free_s = done_s;
      }
      SleepUntil(done_s);
      std::size_t off = 0;
      while (off < replies[i].size() && running_) {
        const ssize_t w = ::write(master_fd_, replies[i].data() + off, replies[i].size() - off);
        if (w > 0) {
          off += static_cast<std::size_t>(w);
        } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
          break;
        } else {
          pollfd p{master_fd_, POLLOUT, 0};
          ::poll(&p, 1, 10);
        }
      }
    }
  }
}

}  // namespace armplan::dynamixel
