// Driver <-> emulator over a real pseudo-terminal: every instruction, the servo's checks, and
// each injected fault giving a bounded retry and a clear error.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "drivers/dynamixel/ax18a.h"
#include "tests/drivers/dynamixel/emulated_bus.h"

namespace armplan::dynamixel {
namespace {

using namespace std::chrono_literals;
using testing::EmulatedBus;

bool Contains(const Status& s, const std::string& text) {
  return s.message().find(text) != std::string::npos;
}

// PROTOCOLS.md: one READ round trip of 2 bytes is 8 + 8 = 16 B = 0.16 ms at 1 Mbps, plus delay.
TEST(ReplyTimeout, WireTimePlusDelayPlusAllowance) {
  EXPECT_NEAR(ReplyTimeoutSeconds(8, 8, 10e-6, 0, 0), 0.16e-3, 1e-12);
  EXPECT_NEAR(ReplyTimeoutSeconds(8, 8, 10e-6, 500e-6, 1e-3), 1.66e-3, 1e-12);
}

TEST_F(EmulatedBus, PingAndScanFindExactlyTheServosThere) {
  for (int id = 1; id <= 7; ++id) {
    StatusOr<ServoReply> r = bus_->Ping(id);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->error_bits, 0);
  }
  StatusOr<std::vector<int>> found = bus_->Scan(0, 12);
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  EXPECT_EQ(*found, (std::vector<int>{1, 2, 3, 4, 5, 6, 7}));
}

TEST_F(EmulatedBus, ScanOverBaudRatesRestoresThePortRate) {
  // A pty has no line speed, so the emulated servos answer at every rate tried.
  const int bauds[] = {1'000'000, 57'142};
  StatusOr<std::vector<Bus::FoundServo>> found = bus_->ScanBaudRates(bauds, 1, 3);
  ASSERT_TRUE(found.ok()) << found.status().ToString();
  ASSERT_EQ(found->size(), 6u);
  EXPECT_EQ((*found)[0].id, 1);
  EXPECT_EQ((*found)[0].baud_bps, 1'000'000);
  EXPECT_EQ((*found)[5].id, 3);
  EXPECT_EQ((*found)[5].baud_bps, 57'142);
  EXPECT_EQ(bus_->port().baud_bps(), 1'000'000);
}

TEST_F(EmulatedBus, AbsentServoIsNoReplyAfterBoundedRetries) {
  StatusOr<ServoReply> r = bus_->Ping(42);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Contains(r.status(), "PING to servo 42 failed after 3 attempts: no reply"))
      << r.status().message();
  EXPECT_EQ(bus_->stats().retries, 2);
  EXPECT_EQ(bus_->stats().timeouts, 3);
}

TEST_F(EmulatedBus, ReadAndWriteOneAndTwoByteFieldsAndBlocks) {
  StatusOr<int> model = bus_->Read2(3, 0);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ(*model, ax18a::kModelNumber);
  ASSERT_TRUE(bus_->Write1(3, 25, 1).ok());
  EXPECT_EQ(*bus_->Read1(3, 25), 1);
  ASSERT_TRUE(bus_->Write2(3, 30, 700).ok());
  EXPECT_EQ(*bus_->Read2(3, 30), 700);
  EXPECT_EQ(TableValue(3, 30, 2), 700);
  // A block: goal position, moving speed and torque limit in one WRITE, read back in one READ.
  const std::vector<uint8_t> block = {0x00, 0x01, 0x64, 0x00, 0x00, 0x02};
  ASSERT_TRUE(bus_->Write(3, 30, block).ok());
  StatusOr<ServoReply> back = bus_->Read(3, 30, 6);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->data, block);
  // The whole table in one READ.
  StatusOr<ServoReply> all = bus_->Read(3, 0, 50);
  ASSERT_TRUE(all.ok()) << all.status().ToString();
  EXPECT_EQ(all->data.size(), 50u);
  EXPECT_EQ(all->data[3], 3);
}

TEST_F(EmulatedBus, ServoRefusesReadOnlyOutOfRangeAndPastTheTable) {
  StatusOr<ServoReply> ro = bus_->Write2(2, 36, 100);  // present position
  ASSERT_FALSE(ro.ok());
  EXPECT_EQ(ro.status().code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(Contains(ro.status(), "servo 2: range error (error byte 0x08)")) << ro.status().message();
  StatusOr<ServoReply> big = bus_->Write2(2, 30, 2000);  // goal position is 0..1023
  ASSERT_FALSE(big.ok());
  EXPECT_TRUE(Contains(big.status(), "range error"));
  EXPECT_EQ(TableValue(2, 30, 2), 512);  // refused writes change nothing
  EXPECT_FALSE(bus_->Write1(2, 16, 3).ok());     // status return level is 0..2
  EXPECT_FALSE(bus_->Write1(2, 10, 0).ok());     // unused address
  StatusOr<ServoReply> past = bus_->Read(2, 45, 10);
  ASSERT_FALSE(past.ok());
  EXPECT_TRUE(Contains(past.status(), "range error"));
  EXPECT_EQ(bus_->stats().retries, 0);  // a refusal is an answer: no retry
}

TEST_F(EmulatedBus, GoalOutsideTheAngleLimitsSetsTheAngleLimitBit) {
  ASSERT_TRUE(bus_->Write2(4, 6, 100).ok());   // CW limit
  ASSERT_TRUE(bus_->Write2(4, 8, 900).ok());   // CCW limit
  StatusOr<ServoReply> r = bus_->Write2(4, 30, 50);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status(), "angle limit error (error byte 0x02)")) << r.status().message();
  EXPECT_TRUE(bus_->Write2(4, 30, 120).ok());
}

TEST_F(EmulatedBus, LockRefusesEepromUntilPowerOff) {
  ASSERT_TRUE(bus_->Write1(5, 47, 1).ok());
  EXPECT_FALSE(bus_->Write1(5, 5, 0).ok());   // return delay is EEPROM
  EXPECT_FALSE(bus_->Write1(5, 47, 0).ok());  // the lock cannot be cleared
  EXPECT_TRUE(bus_->Write2(5, 30, 600).ok()); // goal position stays writable
}

TEST_F(EmulatedBus, RegWriteWaitsForAction) {
  const std::vector<uint8_t> goal = {0x58, 0x02};  // 600
  ASSERT_TRUE(bus_->RegWrite(1, 30, goal).ok());
  ASSERT_TRUE(bus_->RegWrite(2, 30, goal).ok());
  EXPECT_EQ(*bus_->Read1(1, 44), 1);
  EXPECT_EQ(*bus_->Read2(1, 30), 512);
  ASSERT_TRUE(bus_->Action().ok());  // broadcast: no reply expected, none awaited
  EXPECT_EQ(*bus_->Read2(1, 30), 600);
  EXPECT_EQ(*bus_->Read2(2, 30), 600);
  EXPECT_EQ(*bus_->Read1(1, 44), 0);
  // A unicast ACTION is answered.
  ASSERT_TRUE(bus_->RegWrite(3, 30, goal).ok());
  ASSERT_TRUE(bus_->Action(3).ok());
  EXPECT_EQ(*bus_->Read2(3, 30), 600);
}

TEST_F(EmulatedBus, FactoryResetRestoresDefaults) {
  ASSERT_TRUE(bus_->Write1(1, 5, 0).ok());
  ASSERT_TRUE(bus_->Write2(1, 8, 800).ok());
  ASSERT_TRUE(bus_->FactoryReset(1).ok());
  EXPECT_EQ(*bus_->Read1(1, 5), 250);
  EXPECT_EQ(*bus_->Read2(1, 8), 1023);
}

TEST_F(EmulatedBus, SyncWriteReachesEveryServoInOnePacket) {
  std::vector<SyncWriteEntry> entries;
  for (int id = 1; id <= 7; ++id) {
    const int goal = 100 * id;
    entries.push_back({static_cast<uint8_t>(id), {static_cast<uint8_t>(goal & 0xFF), static_cast<uint8_t>(goal >> 8)}});
  }
  const int before = emulator_->InstructionCounts()[0x83];
  ASSERT_TRUE(bus_->SyncWrite(30, 2, entries).ok());
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(*bus_->Read2(id, 30), 100 * id) << id;
  EXPECT_EQ(emulator_->InstructionCounts()[0x83], before + 1);
  // Entries of the wrong size are refused before anything is sent.
  entries[2].data.push_back(0);
  EXPECT_EQ(bus_->SyncWrite(30, 2, entries).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(emulator_->InstructionCounts()[0x83], before + 1);
}

TEST_F(EmulatedBus, BroadcastGetsNoReply) {
  StatusOr<ServoReply> r = bus_->Transact(kBroadcastId, 0x01, {}, 0);
  ASSERT_TRUE(r.ok());
  uint8_t buf[16];
  StatusOr<std::size_t> n = bus_->port().Read(buf, 50ms);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0u) << "a servo answered a broadcast PING";
  // A broadcast WRITE reaches everyone.
  ASSERT_TRUE(bus_->Write1(kBroadcastId, 25, 1).ok());
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(*bus_->Read1(id, 25), 1);
}

TEST_F(EmulatedBus, BulkReadIsAnInstructionErrorOnAnAx) {
  const uint8_t params[] = {0x00, 2, 1, 36};
  StatusOr<ServoReply> r = bus_->Transact(1, 0x92, params, 0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(r.status(), "instruction error (error byte 0x40)")) << r.status().message();
}

TEST_F(EmulatedBus, StatusReturnLevelIsHonoured) {
  ASSERT_TRUE(bus_->Write1(2, 16, 1).ok());
  bus_->SetStatusReturnLevel(2, 1);
  ASSERT_TRUE(bus_->Write2(2, 30, 300).ok());  // no reply expected, none comes
  EXPECT_EQ(*bus_->Read2(2, 30), 300);           // READ still answered
  EXPECT_EQ(bus_->stats().timeouts, 0);
  uint8_t buf[16];
  EXPECT_EQ(*bus_->port().Read(buf, 50ms), 0u);  // and the write really had no reply

  ASSERT_TRUE(bus_->Write1(2, 16, 0).ok());
  bus_->SetStatusReturnLevel(2, 2);             // lie to the bus: it now waits in vain
  StatusOr<ServoReply> read = bus_->Read(2, 30, 2);
  EXPECT_EQ(read.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(bus_->Ping(2).ok());               // PING is answered at level 0
}

TEST_F(EmulatedBus, CorruptedInstructionGetsTheChecksumBitAndIsRetried) {
  std::vector<uint8_t> ping = EncodeInstruction(1, Instruction::kPing, {});
  ping.back() ^= 0x01;
  ASSERT_TRUE(bus_->port().Write(ping).ok());
  PacketParser parser;
  uint8_t buf[16];
  std::optional<ParseEvent> e;
  for (int i = 0; i < 100 && !e; ++i) {
    StatusOr<std::size_t> n = bus_->port().Read(buf, 50ms);
    ASSERT_TRUE(n.ok());
    parser.Feed(std::span<const uint8_t>(buf, *n));
    e = parser.Next();
  }
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->packet.code & error_bit::kChecksum, error_bit::kChecksum);
  EXPECT_EQ(emulator_->BadChecksumCount(), 1);
}

// PROTOCOLS.md: a gap of > 100 ms between bytes makes the servo drop the packet.
TEST_F(EmulatedBus, AGapOfMoreThan100msDropsAHalfPacket) {
  const std::vector<uint8_t> head = {0xFF, 0xFF, 0x01, 0x04, 0x03, 0x19};  // WRITE LED ...
  const std::vector<uint8_t> tail = {0x01, 0xDD};                          // ... = 1, checksum
  ASSERT_TRUE(bus_->port().Write(head).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  ASSERT_TRUE(bus_->port().Write(tail).ok());
  EXPECT_EQ(*bus_->Read1(1, 25), 0) << "the servo joined bytes across a 250 ms gap";
  // Without the gap the same bytes are one packet.
  std::vector<uint8_t> whole = head;
  whole.insert(whole.end(), tail.begin(), tail.end());
  ASSERT_TRUE(bus_->port().Write(whole).ok());
  EXPECT_EQ(*bus_->Read1(1, 25), 1);
}

TEST_F(EmulatedBus, DroppedReplyIsRetried) {
  ASSERT_TRUE(emulator_->DropReplies(3, 1).ok());
  StatusOr<int> v = bus_->Read2(3, 0);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(*v, 18);
  EXPECT_EQ(bus_->stats().retries, 1);
  EXPECT_EQ(bus_->stats().timeouts, 1);
}

TEST_F(EmulatedBus, PersistentlyDroppedRepliesGiveUpAfterMaxAttempts) {
  ASSERT_TRUE(emulator_->DropReplies(3, 100).ok());
  StatusOr<int> v = bus_->Read2(3, 0);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Contains(v.status(), "READ to servo 3 failed after 3 attempts: no reply within"))
      << v.status().message();
  EXPECT_EQ(bus_->stats().timeouts, 3);
}

TEST_F(EmulatedBus, CorruptedReplyChecksumIsRetriedThenReported) {
  ASSERT_TRUE(emulator_->CorruptReplyChecksums(4, 1).ok());
  EXPECT_TRUE(bus_->Ping(4).ok());
  EXPECT_EQ(bus_->stats().bad_checksums, 1);
  EXPECT_EQ(bus_->stats().retries, 1);
  ASSERT_TRUE(emulator_->CorruptReplyChecksums(4, 3).ok());
  StatusOr<ServoReply> r = bus_->Ping(4);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_TRUE(Contains(r.status(), "failed after 3 attempts: bad checksum: expected 0x"))
      << r.status().message();
}

TEST_F(EmulatedBus, DelayedReplies) {
  // Late but inside the timeout: accepted without a retry.
  ASSERT_TRUE(emulator_->DelayReplies(5, 1, 0.01).ok());
  EXPECT_TRUE(bus_->Ping(5).ok());
  EXPECT_EQ(bus_->stats().retries, 0);
  // Later than every attempt's timeout: a clear no-reply error, then the bus recovers.
  ASSERT_TRUE(emulator_->DelayReplies(5, 1, 3 * testing::kTestLatencyAllowanceS + 0.3).ok());
  StatusOr<ServoReply> r = bus_->Ping(5);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded);
  std::this_thread::sleep_for(std::chrono::duration<double>(0.5));  // the late replies land
  StatusOr<int> v = bus_->Read2(5, 0);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(*v, 18);
}

TEST_F(EmulatedBus, AlarmBitsArriveWithTheReplyAndShutDownTorque) {
  ASSERT_TRUE(bus_->Write1(6, 24, 1).ok());
  ASSERT_TRUE(emulator_->SetAlarm(6, error_bit::kOverload | error_bit::kOverheating).ok());
  StatusOr<ServoReply> r = bus_->Ping(6);
  ASSERT_TRUE(r.ok()) << r.status().ToString();  // an alarm is not a failed transaction
  EXPECT_EQ(r->error_bits, 0x24);
  StatusOr<ServoReply> limit = bus_->Read(6, 34, 2);
  ASSERT_TRUE(limit.ok());
  EXPECT_EQ(limit->data, (std::vector<uint8_t>{0, 0}));  // alarm shutdown: torque limit 0
  EXPECT_EQ(limit->error_bits, 0x24);
  ASSERT_TRUE(emulator_->SetAlarm(6, 0).ok());
  EXPECT_EQ(bus_->Ping(6)->error_bits, 0);
}

TEST_F(EmulatedBus, DisconnectedServoIsSilentAndComesBack) {
  ASSERT_TRUE(emulator_->SetConnected(7, false).ok());
  EXPECT_EQ(bus_->Ping(7).status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(bus_->Ping(6).ok());
  ASSERT_TRUE(emulator_->SetConnected(7, true).ok());
  EXPECT_TRUE(bus_->Ping(7).ok());
}

TEST_F(EmulatedBus, VanishedBusIsAnErrorNotAHang) {
  emulator_.reset();
  StatusOr<ServoReply> r = bus_->Ping(1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
}

// An unplugged USB adapter that is plugged back in: its udev symlink names the new device. Here
// the bus is opened on an emulator's link; that emulator goes away and another takes the link.
TEST(BusReopen, APortThatFailedIsReopenedAtItsPathOnceTheDeviceIsBack) {
  const std::string link = ::testing::TempDir() + "/armplan_bus_reopen_" +
                           std::to_string(::getpid());
  StatusOr<std::unique_ptr<Emulator>> first = Emulator::Start({});
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  ASSERT_TRUE((*first)->Link(link).ok());
  StatusOr<std::unique_ptr<serial::Port>> port = serial::Port::Open(link, 1'000'000);
  ASSERT_TRUE(port.ok()) << port.status().ToString();
  BusOptions options;
  options.latency_allowance_s = testing::kTestLatencyAllowanceS;
  options.reopen_interval_s = 0.05;
  Bus bus(std::move(*port), options);
  ASSERT_TRUE(bus.Ping(1).ok());

  first->reset();  // unplugged: the pty hangs up and the link is gone
  StatusOr<ServoReply> lost = bus.Ping(1);
  ASSERT_EQ(lost.status().code(), StatusCode::kUnavailable) << lost.status().ToString();
  EXPECT_TRUE(Contains(lost.status(), "reopened on the next call")) << lost.status().ToString();
  // Still unplugged: the reopen fails and says why; SYNC_WRITE goes the same way.
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  StatusOr<ServoReply> absent = bus.Ping(1);
  ASSERT_EQ(absent.status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(Contains(absent.status(), "cannot open serial port " + link))
      << absent.status().ToString();
  const SyncWriteEntry entry{1, {0x00, 0x02}};
  EXPECT_EQ(bus.SyncWrite(30, 2, std::span(&entry, 1)).code(), StatusCode::kUnavailable);

  StatusOr<std::unique_ptr<Emulator>> second = Emulator::Start({});  // plugged back in
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  ASSERT_TRUE((*second)->Link(link).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  StatusOr<ServoReply> back = bus.Ping(1);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_TRUE(bus.Write2(1, 30, 600).ok());
  StatusOr<int> goal_ticks = bus.Read2(1, 30);
  ASSERT_TRUE(goal_ticks.ok()) << goal_ticks.status().ToString();
  EXPECT_EQ(*goal_ticks, 600);
  EXPECT_EQ(bus.stats().port_failures, 1);
  EXPECT_EQ(bus.stats().reopens, 1);
  EXPECT_EQ(bus.port().baud_bps(), 1'000'000);
}

TEST_F(EmulatedBus, ConcurrentCallersGetTheirOwnReplies) {
  for (int id = 1; id <= 4; ++id) ASSERT_TRUE(bus_->Write2(id, 30, 100 + id).ok());
  std::vector<std::thread> threads;
  std::atomic<int> wrong{0};
  for (int id = 1; id <= 4; ++id) {
    threads.emplace_back([&, id] {
      for (int i = 0; i < 100; ++i) {
        StatusOr<int> v = bus_->Read2(id, 30);
        if (!v.ok() || *v != 100 + id) ++wrong;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(bus_->stats().mismatched_replies, 0);
}

TEST_F(EmulatedBus, FieldsByNameAreCheckedBeforeWriting) {
  const ax18a::Field& goal = *ax18a::FindField("goal_position");
  StatusOr<ServoReply> big = ax18a::WriteField(*bus_, 2, goal, 1024);
  EXPECT_EQ(big.status().message(), "goal_position: expected a value in [0, 1023], got 1024");
  StatusOr<ServoReply> ro = ax18a::WriteField(*bus_, 2, *ax18a::FindField("moving"), 1);
  EXPECT_EQ(ro.status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(bus_->stats().bytes_written, 0);  // refused before anything went on the wire
  ASSERT_TRUE(ax18a::WriteField(*bus_, 2, goal, 1023).ok());
  EXPECT_EQ(*ax18a::ReadField(*bus_, 2, goal), 1023);
  EXPECT_EQ(*ax18a::ReadField(*bus_, 2, *ax18a::FindField("model_number")), 18);
  EXPECT_EQ(*ax18a::ReadField(*bus_, 2, *ax18a::FindField("status_return_level")), 2);
}

TEST_F(EmulatedBus, RejectsBadArgumentsBeforeSending) {
  EXPECT_EQ(bus_->Ping(254).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bus_->Read(1, 0, 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bus_->Write1(1, 25, 256).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bus_->stats().bytes_written, 0);
}

}  // namespace
}  // namespace armplan::dynamixel
