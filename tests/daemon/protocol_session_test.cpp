// Replays the cansend session of docs/job-protocol.md through the decoder, the job assembler and
// the state machine, and compares every reply with the candump lines of the document. The
// document is the test's input, so it cannot drift from the code.

#include <gtest/gtest.h>

#include <deque>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/can/frame_text.hpp"
#include "gantry/job_file.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "session_machine.hpp"

namespace gantry::daemon {
namespace {

struct Block {
  std::string kind;  // "cansend", "candump", "toml"
  std::vector<std::string> lines;
};

std::vector<Block> read_blocks(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<Block> blocks;
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) {
      if (inside) {
        inside = false;
      } else {
        inside = true;
        blocks.push_back({line.substr(3), {}});
      }
      continue;
    }
    if (inside) blocks.back().lines.push_back(line);
  }
  return blocks;
}

can::Frame parse_cansend_line(const std::string& line) {
  const std::string prefix = "cansend vcan0 ";
  EXPECT_EQ(line.rfind(prefix, 0), 0u) << line;
  auto f = can::parse_cansend(line.substr(prefix.size()));
  EXPECT_TRUE(f.has_value()) << line;
  return f.value_or(can::Frame{});
}

// "  vcan0  681   [4]  80 00 46 00"
can::Frame parse_candump_line(const std::string& line) {
  std::istringstream s(line);
  std::string iface, id, len;
  s >> iface >> id >> len;
  EXPECT_EQ(iface, "vcan0") << line;
  can::Frame f;
  f.id = static_cast<std::uint32_t>(std::stoul(id, nullptr, 16));
  f.len = static_cast<std::uint8_t>(std::stoi(len.substr(1, len.size() - 2)));
  for (int i = 0; i < f.len; ++i) {
    std::string b;
    s >> b;
    f.data[i] = static_cast<std::uint8_t>(std::stoul(b, nullptr, 16));
  }
  return f;
}

class ProtocolSession : public ::testing::Test {
 protected:
  void SetUp() override {
    blocks_ = read_blocks(GANTRY_JOB_PROTOCOL_DOC);
    ASSERT_FALSE(blocks_.empty());
  }
  std::vector<Block> blocks_;
};

TEST_F(ProtocolSession, RepliesMatchTheDocument) {
  test::SessionMachine m;
  int cansend_blocks = 0;
  int replies = 0;
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    if (blocks_[b].kind != "cansend") continue;
    ++cansend_blocks;
    ASSERT_LT(b + 1, blocks_.size());
    ASSERT_EQ(blocks_[b + 1].kind, "candump") << "a cansend block must be followed by its replies";
    std::deque<can::Frame> got;
    for (const auto& line : blocks_[b].lines) {
      for (const auto& f : m.send(parse_cansend_line(line))) got.push_back(f);
    }
    for (const auto& line : blocks_[b + 1].lines) {
      const can::Frame want = parse_candump_line(line);
      // Replies the runtime causes (plan done, progress, motion done) are produced by injecting
      // the event the line describes; the state machine must then emit exactly that line.
      if (got.empty()) {
        for (const auto& f : m.runtime_event_for(want)) got.push_back(f);
      }
      ASSERT_FALSE(got.empty()) << "expected " << line << " but the daemon sent nothing";
      EXPECT_EQ(can::to_cansend(got.front()), can::to_cansend(want)) << "at " << line;
      got.pop_front();
      ++replies;
    }
    for (const auto& f : got) ADD_FAILURE() << "unexpected reply " << can::to_cansend(f);
  }
  EXPECT_GE(cansend_blocks, 5);
  EXPECT_GE(replies, 10);
  EXPECT_EQ(m.group().state(), motion::State::kStandstill);

  // The job the daemon planned is the job file of the document.
  ASSERT_TRUE(m.planned_job().has_value());
  const Block* toml = nullptr;
  for (const auto& blk : blocks_) {
    if (blk.kind == "toml") toml = &blk;
  }
  ASSERT_NE(toml, nullptr);
  std::string text;
  for (const auto& l : toml->lines) text += l + "\n";
  auto job = parse_job_file(text, "docs/job-protocol.md");
  ASSERT_TRUE(job.is_ok()) << job.error().message;
  const PlanRequest& got = m.planned_job()->request;
  EXPECT_EQ(m.planned_job()->id, 7);
  EXPECT_EQ(got.method, job.value().request.method);
  EXPECT_EQ(got.repetitions, job.value().request.repetitions);
  ASSERT_EQ(got.via_points.rows(), job.value().request.via_points.rows());
  EXPECT_TRUE(got.via_points.isApprox(job.value().request.via_points, 1e-12));
  ASSERT_EQ(got.limits.axes.size(), 3u);
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(got.limits.axes[a].v_max, m.machine().limits.axes[a].v_max);
    EXPECT_EQ(got.limits.axes[a].j_min, m.machine().limits.axes[a].j_min);
  }
}

// The PLAN_RESULT of the document is what the planner really computes for the job (within 5 %, so
// that planner improvements show up here as a prompt to update the document, not as noise).
TEST_F(ProtocolSession, PlanTimeIsThePlanners) {
  test::SessionMachine m;
  std::uint32_t doc_ms = 0;
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    if (blocks_[b].kind == "cansend") {
      for (const auto& line : blocks_[b].lines) m.send(parse_cansend_line(line));
    }
    if (blocks_[b].kind == "candump") {
      for (const auto& line : blocks_[b].lines) {
        auto r = protocol::decode_reply(parse_candump_line(line));
        if (r && std::holds_alternative<protocol::PlanResult>(*r)) {
          doc_ms = std::get<protocol::PlanResult>(*r).total_time_ms;
        }
        // The end of the HOME comes from the runtime: without it the group stays in Homing.
        const auto* done = r ? std::get_if<protocol::Done>(&*r) : nullptr;
        if (done && done->job == 0) m.runtime_event_for(parse_candump_line(line));
      }
    }
  }
  ASSERT_TRUE(m.planned_job().has_value());
  ASSERT_GT(doc_ms, 0u);
  auto plan = plan_time_optimal(m.planned_job()->request);
  ASSERT_TRUE(plan.is_ok()) << plan.error().message;
  EXPECT_NEAR(plan.value().trajectory.duration() * 1000.0, doc_ms, 0.05 * doc_ms);
}

TEST_F(ProtocolSession, EncoderSendsTheDocumentsFrames) {
  std::vector<can::Frame> doc_frames;
  can::Frame last_commit;
  std::string toml;
  for (const auto& blk : blocks_) {
    if (blk.kind == "toml") {
      for (const auto& l : blk.lines) toml += l + "\n";
    }
    if (blk.kind != "cansend") continue;
    for (const auto& line : blk.lines) {
      const can::Frame f = parse_cansend_line(line);
      if (f.data[0] == 0x40) last_commit = f;
      if (f.data[0] == 0x01 || (f.data[0] >= 0x10 && f.data[0] <= 0x30)) doc_frames.push_back(f);
    }
  }
  doc_frames.push_back(last_commit);
  auto job = parse_job_file(toml, "docs/job-protocol.md");
  ASSERT_TRUE(job.is_ok());
  protocol::EncodeOptions o;
  o.job_id = 7;
  auto frames = protocol::encode_job(job.value(), o);
  ASSERT_TRUE(frames.is_ok()) << frames.error().message;
  ASSERT_EQ(frames.value().size(), doc_frames.size());
  for (std::size_t i = 0; i < doc_frames.size(); ++i) {
    EXPECT_EQ(can::to_cansend(frames.value()[i]), can::to_cansend(doc_frames[i])) << "frame " << i;
  }
}

}  // namespace
}  // namespace gantry::daemon
