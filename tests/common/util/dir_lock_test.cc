#include "common/util/dir_lock.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include "common/util/check.h"

namespace cher {
namespace {

namespace fs = std::filesystem;

class DirectoryLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cher-lock-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "run.lock").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string path_;
};

TEST_F(DirectoryLockTest, ASecondTakerIsRefusedWithTheHolderNamed) {
  DirectoryLock first = DirectoryLock::Acquire(path_, "cher-learner");
  EXPECT_TRUE(DirectoryLock::IsHeld(path_));
  const auto holder = DirectoryLock::ReadHolder(path_);
  ASSERT_TRUE(holder.has_value());
  EXPECT_EQ(holder->pid, ::getpid());
  EXPECT_EQ(holder->role, "cher-learner");
  try {
    DirectoryLock::Acquire(path_, "cher-coordinator train");
    FAIL() << "a second lock was granted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("pid " + std::to_string(::getpid())), std::string::npos) << what;
    EXPECT_NE(what.find("cher-learner"), std::string::npos) << what;
  }
  // the refusal changed nothing
  EXPECT_EQ(DirectoryLock::ReadHolder(path_)->role, "cher-learner");
}

TEST_F(DirectoryLockTest, ReleasedByDestructionAndByMove) {
  { DirectoryLock lock = DirectoryLock::Acquire(path_, "a"); }
  EXPECT_FALSE(DirectoryLock::IsHeld(path_));
  DirectoryLock moved = DirectoryLock::Acquire(path_, "b");
  DirectoryLock target = std::move(moved);
  EXPECT_TRUE(DirectoryLock::IsHeld(path_));
  target = DirectoryLock::Acquire((dir_ / "other.lock").string(), "c");
  EXPECT_FALSE(DirectoryLock::IsHeld(path_));
}

TEST_F(DirectoryLockTest, AStaleLockOfADeadProcessIsTakenOver) {
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    DirectoryLock lock = DirectoryLock::Acquire(path_, "dead");
    ::_exit(0);  // dies holding it: the kernel drops the lock, the text stays
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_EQ(DirectoryLock::ReadHolder(path_)->pid, child);
  EXPECT_FALSE(DirectoryLock::IsHeld(path_));
  DirectoryLock lock = DirectoryLock::Acquire(path_, "alive");
  EXPECT_EQ(DirectoryLock::ReadHolder(path_)->pid, ::getpid());
  EXPECT_EQ(DirectoryLock::ReadHolder(path_)->role, "alive");
}

TEST_F(DirectoryLockTest, AnUnwritableDirectoryIsAClearError) {
  try {
    DirectoryLock::Acquire((dir_ / "missing" / "run.lock").string(), "x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open lock file"), std::string::npos);
  }
}

}  // namespace
}  // namespace cher
