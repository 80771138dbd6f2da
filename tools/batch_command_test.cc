// End-to-end tests of `vggt-slam batch` (issue 17): the local worker pool,
// the Slurm scripts, and real Slurm job arrays on a one-node cluster that
// the test starts itself from Debian's slurmctld and slurmd.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using testing::Contains;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

testing::CommandResult Cli(const std::string& arguments) {
  return testing::RunCommand(Quoted(testing::CliPath()) + " " + arguments);
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

fs::path SevenScenes() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

// Links to 7-Scenes colour frames first..last (step) in a folder of their
// own, as a user's photo set.
fs::path ColourFolder(const std::string& label, int first, int last, int step) {
  const fs::path folder = testing::MakeTempDir(label);
  for (int frame = first; frame <= last; frame += step) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
    fs::create_symlink(SevenScenes() / name, folder / name);
  }
  return folder;
}

std::string SimFlags() {
  return "--predictor sim --sim_dataset_path " + SevenScenes().string() +
         " --sim_noise vggt --submap_size 3 --max_loops 3 "
         "--match_threshold 0.3 --quiet";
}

std::string TinyVggtFlags() {
  return "--model_config " +
         (testing::SourceDir() / "models/configs/vggt-tiny-test.json")
             .string() +
         " --model_path " +
         testing::SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors")
             .string() +
         " --retrieval_model_config " +
         (testing::SourceDir() / "models/configs/salad-tiny-test.json")
             .string() +
         " --retrieval_model_path " +
         testing::SharedPath(
             "fixtures/salad/salad_vpr_tiny.weights.safetensors")
             .string() +
         " --device cpu --precision fp32 --num_threads 1 --submap_size 4 "
         "--quiet";
}

// The one-process run of a set, for comparison.
fs::path Reference(const std::string& label,
                   const fs::path& images,
                   const std::string& flags) {
  const fs::path out = testing::MakeTempDir(label);
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(out) + " " + flags);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return out;
}

void ExpectSameOutputs(const fs::path& out, const fs::path& reference) {
  for (const char* file : {"trajectory_tum.txt",
                           "sparse/0/cameras.bin",
                           "sparse/0/images.bin",
                           "sparse/0/points3D.bin",
                           "dense/points.ply"}) {
    EXPECT_FALSE(Slurp(reference / file).empty()) << reference / file;
    EXPECT_TRUE(Slurp(out / file) == Slurp(reference / file)) << out / file;
  }
}

fs::path WriteManifest(const fs::path& dir,
                       const std::vector<std::string>& lines) {
  const fs::path manifest = dir / "sets.tsv";
  std::ofstream out(manifest);
  for (const std::string& line : lines) out << line << "\n";
  return manifest;
}

// A one-node Slurm cluster in a temp folder: slurmctld and slurmd from
// Debian's packages, AuthType=auth/none, on free loopback ports, stopped by
// PID when the test ends. Client commands find it through SLURM_CONF.
class SlurmCluster {
 public:
  static std::unique_ptr<SlurmCluster> Start(std::string* why) {
    for (const char* binary :
         {"/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/bin/sbatch"}) {
      if (!fs::exists(binary)) {
        *why = std::string(binary) +
               " is missing (Debian's slurmctld, slurmd and slurm-client; "
               "scripts/setup.sh installs them)";
        return nullptr;
      }
    }
    auto cluster = std::unique_ptr<SlurmCluster>(new SlurmCluster());
    if (!cluster->Boot(why)) return nullptr;
    return cluster;
  }

  ~SlurmCluster() {
    for (pid_t pid : {slurmd_, slurmctld_}) {
      if (pid <= 0) continue;
      kill(pid, SIGTERM);
      int status = 0;
      waitpid(pid, &status, 0);
    }
    unsetenv("SLURM_CONF");
  }

  // Waits until no job is queued or running; false on timeout.
  bool WaitIdle(std::chrono::seconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const testing::CommandResult queue = testing::RunCommand("squeue -h");
      if (queue.exit_code == 0 && queue.out.empty()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return false;
  }

  const fs::path& folder() const { return folder_; }

 private:
  SlurmCluster() = default;

  static int FreePort() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = 0;
    socklen_t length = sizeof(address);
    int port = -1;
    if (bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
        getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      port = ntohs(address.sin_port);
    }
    close(fd);
    return port;
  }

  bool Boot(std::string* why) {
    folder_ = testing::MakeTempDir("slurm");
    for (const char* sub : {"state", "spool"}) {
      fs::create_directories(folder_ / sub);
    }
    const passwd* user = getpwuid(getuid());
    const std::string name = user != nullptr ? user->pw_name : "root";
    const fs::path conf = folder_ / "slurm.conf";
    std::ofstream(conf)
        << "ClusterName=vggtslamtest\n"
        << "SlurmctldHost=localhost\n"
        << "SlurmctldPort=" << FreePort() << "\n"
        << "SlurmdPort=" << FreePort() << "\n"
        << "AuthType=auth/none\nCredType=cred/none\n"
        << "SlurmUser=" << name << "\nSlurmdUser=" << name << "\n"
        << "StateSaveLocation=" << (folder_ / "state").string() << "\n"
        << "SlurmdSpoolDir=" << (folder_ / "spool").string() << "\n"
        << "SlurmctldPidFile=" << (folder_ / "slurmctld.pid").string() << "\n"
        << "SlurmdPidFile=" << (folder_ / "slurmd.pid").string() << "\n"
        << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
        << "SchedulerType=sched/builtin\nSelectType=select/cons_tres\n"
        << "SelectTypeParameters=CR_Core\nReturnToService=2\n"
        << "MpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n"
        << "AccountingStorageType=accounting_storage/none\n"
        << "NodeName=localhost CPUs=2 State=UNKNOWN\n"
        << "PartitionName=debug Nodes=localhost Default=YES "
           "MaxTime=INFINITE State=UP OverSubscribe=YES\n";
    setenv("SLURM_CONF", conf.c_str(), 1);
    slurmctld_ =
        testing::Spawn({"/usr/sbin/slurmctld", "-D", "-f", conf.string()},
                       folder_ / "slurmctld.log");
    slurmd_ = testing::Spawn(
        {"/usr/sbin/slurmd", "-D", "-N", "localhost", "-f", conf.string()},
        folder_ / "slurmd.log");
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      const testing::CommandResult state =
          testing::RunCommand("sinfo -h -o %t");
      if (state.exit_code == 0 && Contains(state.out, "idle")) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    *why = "the one-node Slurm did not come up within 30 s; see " +
           folder_.string();
    return false;
  }

  fs::path folder_;
  pid_t slurmctld_ = -1;
  pid_t slurmd_ = -1;
};

// Acceptance: a staged reconstruct with the simulator and one with the tiny
// VGGT and SALAD, each as job arrays on a real Slurm, equal byte for byte
// their one-process runs.
TEST(BatchCommandTest, SlurmJobArraysGiveTheSingleProcessResults) {
  std::string why;
  const std::unique_ptr<SlurmCluster> slurm = SlurmCluster::Start(&why);
  ASSERT_NE(slurm, nullptr) << why;
  const fs::path sim_images = ColourFolder("batch_slurm_sim", 0, 399, 1);
  const fs::path vggt_images = ColourFolder("batch_slurm_vggt", 0, 150, 10);
  const fs::path sim_reference =
      Reference("batch_slurm_sim_ref", sim_images, SimFlags());
  const fs::path vggt_reference =
      Reference("batch_slurm_vggt_ref", vggt_images, TinyVggtFlags());
  const fs::path dir = testing::MakeTempDir("batch_slurm");
  const fs::path manifest =
      WriteManifest(dir,
                    {sim_images.string() + "\tsim\t" + SimFlags(),
                     vggt_images.string() + "\tvggt\t" + TinyVggtFlags()});
  const testing::CommandResult submitted =
      Cli("batch --engine slurm --shards 2 --cpus_per_task 1 --manifest " +
          Quoted(manifest));
  ASSERT_EQ(submitted.exit_code, 0) << submitted.err;
  EXPECT_TRUE(Contains(submitted.out, "set 1 (")) << submitted.out;
  EXPECT_TRUE(Contains(submitted.out, "submitted 8 sbatch scripts"));
  ASSERT_TRUE(slurm->WaitIdle(std::chrono::minutes(10)));
  ExpectSameOutputs(dir / "sim", sim_reference);
  ExpectSameOutputs(dir / "vggt", vggt_reference);
  EXPECT_TRUE(Contains(Slurp(dir / "sets.tsv.batch/set_001/logs/predict_1.log"),
                       "--stage predict --shard 1/2: "));
}

// Acceptance: one array task cancelled mid-run (scancel); the batch
// submitted again finishes with the same result, and the submaps that the
// cancelled task had finished are not computed again.
TEST(BatchCommandTest, CancelledShardIsResumedWithoutRedoingItsSubmaps) {
  std::string why;
  const std::unique_ptr<SlurmCluster> slurm = SlurmCluster::Start(&why);
  ASSERT_NE(slurm, nullptr) << why;
  const fs::path images = ColourFolder("batch_cancel_in", 0, 399, 1);
  const fs::path reference = Reference("batch_cancel_ref", images, SimFlags());
  const fs::path dir = testing::MakeTempDir("batch_cancel");
  // 0.3 s per simulated submap: long enough to cancel in the middle.
  const fs::path manifest = WriteManifest(
      dir, {images.string() + "\tout\t" + SimFlags() + " --sim_network_s 0.3"});
  const std::string batch =
      "batch --engine slurm --shards 2 --cpus_per_task 1 "
      "--quiet --manifest " +
      Quoted(manifest);
  const testing::CommandResult first = Cli(batch);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  // "set 0 (...): plan ID predict ID verify ID finish ID"
  std::istringstream words(first.out.substr(first.out.find("predict ")));
  std::string word;
  std::string predict_job;
  words >> word >> predict_job;
  ASSERT_FALSE(predict_job.empty()) << first.out;
  const fs::path cache = dir / "out/cache";
  const auto submap = [&](int k) {
    char name[64];
    std::snprintf(name, sizeof(name), "submap_%06d.safetensors", k);
    return cache / name;
  };
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!fs::exists(submap(3)) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(submap(3)));
  ASSERT_EQ(testing::RunCommand("scancel " + predict_job + "_1").exit_code, 0);
  ASSERT_TRUE(slurm->WaitIdle(std::chrono::minutes(5)));
  EXPECT_FALSE(fs::exists(dir / "out/report.json"));
  // What the cancelled shard (odd submaps) had finished.
  std::map<fs::path, fs::file_time_type> finished;
  int last_odd = 1;
  for (int k = 1; fs::exists(submap(k)); k += 2) {
    finished[submap(k)] = fs::last_write_time(submap(k));
    last_odd = k;
  }
  ASSERT_GE(finished.size(), 2u);
  EXPECT_FALSE(fs::exists(cache / "loops_000000.safetensors"));

  const testing::CommandResult again = Cli(batch);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  ASSERT_TRUE(slurm->WaitIdle(std::chrono::minutes(10)));
  ExpectSameOutputs(dir / "out", reference);
  for (const auto& [path, time] : finished) {
    EXPECT_TRUE(fs::last_write_time(path) == time) << path << " was redone";
  }
  const std::string log =
      Slurp(dir / "sets.tsv.batch/set_000/logs/predict_1.log");
  EXPECT_TRUE(Contains(log, std::to_string(finished.size()) + " already in"))
      << log << " (last finished odd submap " << last_odd << ")";
}

// Acceptance: `batch --engine local` over three small photo sets gives each
// set's one-process result.
TEST(BatchCommandTest, LocalEngineReconstructsThreePhotoSets) {
  const fs::path dir = testing::MakeTempDir("batch_local_e2e");
  std::vector<std::string> lines;
  std::vector<fs::path> references;
  const int ranges[3][2] = {{0, 129}, {130, 259}, {260, 399}};
  for (int s = 0; s < 3; ++s) {
    const fs::path images = ColourFolder(
        "batch_local_in" + std::to_string(s), ranges[s][0], ranges[s][1], 2);
    references.push_back(
        Reference("batch_local_ref" + std::to_string(s), images, SimFlags()));
    lines.push_back(images.string() + "\tset" + std::to_string(s) + "\t" +
                    SimFlags());
  }
  const fs::path manifest = WriteManifest(dir, lines);
  const testing::CommandResult run =
      Cli("batch --engine local --shards 2 --workers 2 --quiet --manifest " +
          Quoted(manifest));
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  EXPECT_TRUE(Contains(run.out, "3 sets, 18 of 18 tasks done, 0 failed"))
      << run.out;
  for (int s = 0; s < 3; ++s) {
    ExpectSameOutputs(dir / ("set" + std::to_string(s)), references[s]);
  }
  // Run again: every stage finds its work done.
  const testing::CommandResult again = Cli(
      "batch --engine local --shards 2 --quiet --manifest " + Quoted(manifest));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(Contains(Slurp(dir / "sets.tsv.batch/set_002/logs/predict_0.log"),
                       ": 0 submaps computed"));
}

// --dry_run 1 writes the scripts and submits nothing (no Slurm is running
// here, so a submission would fail); a bad manifest is one line.
TEST(BatchCommandTest, DryRunWritesScriptsOnlyAndBadManifestsAreOneLine) {
  const fs::path dir = testing::MakeTempDir("batch_dry_run_e2e");
  const fs::path manifest =
      WriteManifest(dir, {"images\tout\t--submap_size 8"});
  const testing::CommandResult run =
      Cli("batch --engine slurm --dry_run 1 --shards 3 --gres gpu:1 "
          "--manifest " +
          Quoted(manifest));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(Contains(run.out, "wrote 4 sbatch scripts")) << run.out;
  const fs::path predict = dir / "sets.tsv.batch/set_000/predict.sbatch";
  EXPECT_TRUE(Contains(Slurp(predict), "#SBATCH --array=0-2"));
  EXPECT_TRUE(Contains(Slurp(predict), "'--submap_size' '8'"));
  const testing::CommandResult bad = Cli(
      "batch --manifest " + Quoted(WriteManifest(dir, {"only-one-folder"})));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_TRUE(Contains(bad.err, "sets.tsv:1: expected IMAGE_FOLDER"))
      << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
}

}  // namespace
}  // namespace vggt_slam
