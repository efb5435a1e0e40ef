// FlightRecorder with a real telemetry hub: what is published while recording is in the file,
// in order, per channel; chunks reach the disk while it runs; Start and Stop refuse misuse.
#include "server/record/flight_recorder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "common/str_format.h"
#include "tests/server/record/mcap_test_reader.h"

namespace armplan::record {
namespace {

std::string TempPath(const std::string& name) {
  return StrFormat("%s/%s_%d.mcap", ::testing::TempDir().c_str(), name.c_str(),
                   static_cast<int>(::getpid()));
}

view::ChannelSpec Spec(const std::string& topic) {
  view::ChannelSpec spec;
  spec.topic = topic;
  spec.schema_name = "test.Counter";
  spec.schema = R"({"type":"object","properties":{"i":{"type":"integer"}}})";
  return spec;
}

// Messages of one topic, in file order.
std::vector<mcap_test::Message> OnTopic(const mcap_test::ReadFile& r, const std::string& topic) {
  std::vector<mcap_test::Message> out;
  for (const auto& m : r.messages) {
    if (r.topics.at(m.channel_id) == topic) out.push_back(m);
  }
  return out;
}

TEST(FlightRecorder, RecordsEveryHubChannelAndTheRpcRecordsInOrder) {
  auto hub = std::make_shared<view::Hub>();
  const view::ChannelId a = *hub->AddChannel(Spec("/a"));
  hub->Publish(a, view::NowNs(), R"({"i":-1})");  // before the recording: not in it
  FlightRecorder recorder(hub);
  const std::string path = TempPath("hub");
  ASSERT_TRUE(recorder.Start(path, true).ok());
  const view::ChannelId b = *hub->AddChannel(Spec("/b"));  // added while recording
  std::thread pa([&] {
    for (int i = 0; i < 300; ++i) hub->Publish(a, view::NowNs(), StrFormat(R"({"i":%d})", i));
  });
  std::thread pb([&] {
    for (int i = 0; i < 200; ++i) hub->Publish(b, view::NowNs(), StrFormat(R"({"i":%d})", i));
  });
  for (int i = 0; i < 50; ++i) recorder.RecordRpc(kRpcTopic, StrFormat(R"({"call_id":%d})", i));
  pa.join();
  pb.join();
  StatusOr<RecordingStatus> done = recorder.Stop();
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_FALSE(recorder.recording());
  EXPECT_EQ(done->dropped, 0u);
  EXPECT_EQ(done->messages, 550u);
  hub->Publish(a, view::NowNs(), R"({"i":1000})");  // after: nowhere, and no crash

  const std::string file = mcap_test::ReadAll(path);
  EXPECT_EQ(done->bytes, file.size());
  const mcap_test::ReadFile r = mcap_test::Read(file);
  ASSERT_TRUE(r.footer);
  ASSERT_EQ(r.messages.size(), 550u);
  const auto on_a = OnTopic(r, "/a"), on_b = OnTopic(r, "/b"), rpc = OnTopic(r, kRpcTopic);
  ASSERT_EQ(on_a.size(), 300u);
  ASSERT_EQ(on_b.size(), 200u);
  ASSERT_EQ(rpc.size(), 50u);
  for (int i = 0; i < 300; ++i) {
    EXPECT_EQ(on_a[i].data, StrFormat(R"({"i":%d})", i));
    EXPECT_EQ(on_a[i].sequence, static_cast<uint32_t>(i));
  }
  for (int i = 0; i < 200; ++i) EXPECT_EQ(on_b[i].data, StrFormat(R"({"i":%d})", i));
  for (int i = 0; i < 50; ++i) EXPECT_EQ(rpc[i].data, StrFormat(R"({"call_id":%d})", i));
  uint64_t last = 0;
  for (const auto& m : r.messages) {  // one clock for the whole file, never going back
    EXPECT_GE(m.log_time_ns, last);
    last = m.log_time_ns;
  }
  std::map<std::string, uint64_t> counts(done->channels.begin(), done->channels.end());
  EXPECT_EQ(counts["/a"], 300u);
  EXPECT_EQ(counts["/b"], 200u);
  EXPECT_EQ(counts[kRpcTopic], 50u);
  EXPECT_EQ(counts[kRpcStreamTopic], 0u);
  std::remove(path.c_str());
}

TEST(FlightRecorder, ChunksReachTheDiskWhileItRecords) {
  auto hub = std::make_shared<view::Hub>();
  const view::ChannelId a = *hub->AddChannel(Spec("/a"));
  RecorderOptions options;
  options.chunk_period_s = 0.05;
  FlightRecorder recorder(hub, options);
  const std::string path = TempPath("periodic");
  ASSERT_TRUE(recorder.Start(path, true).ok());
  for (int i = 0; i < 20; ++i) hub->Publish(a, view::NowNs(), R"({"i":0})");
  // What a crash would leave: wait (bounded) until the periodic chunk holds all 20.
  std::size_t on_disk = 0;
  for (int tries = 0; tries < 500 && on_disk < 20; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    on_disk =
        mcap_test::Read(mcap_test::ReadAll(path), /*tolerate_truncation=*/true).messages.size();
  }
  EXPECT_EQ(on_disk, 20u);
  EXPECT_TRUE(recorder.Snapshot().recording);
  EXPECT_EQ(recorder.Snapshot().messages, 20u);
  ASSERT_TRUE(recorder.Stop().ok());
  std::remove(path.c_str());
}

TEST(FlightRecorder, RefusesASecondStartAStopWithoutOneAndAnExistingFile) {
  FlightRecorder recorder(nullptr);  // no hub: the RPC channels only
  const std::string path = TempPath("refusals");
  EXPECT_EQ(recorder.Stop().status().code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(recorder.Snapshot().recording);
  recorder.RecordRpc(kRpcTopic, "{}");  // not recording: dropped, harmlessly
  ASSERT_TRUE(recorder.Start(path, true).ok());
  const auto again = recorder.Start(TempPath("other"), true);
  EXPECT_EQ(again.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(again.status().message().find(path), std::string::npos);
  recorder.RecordRpc(kRpcStreamTopic, R"({"index":0})");
  StatusOr<RecordingStatus> done = recorder.Stop();
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->messages, 1u);
  EXPECT_EQ(recorder.Start(path, /*overwrite=*/false).status().code(), StatusCode::kAlreadyExists);
  const mcap_test::ReadFile r = mcap_test::Read(mcap_test::ReadAll(path));
  EXPECT_EQ(r.topics.size(), 2u);  // /rpc and /rpc/stream
  std::remove(path.c_str());
}

}  // namespace
}  // namespace armplan::record
