// Tests coordinator/port_lock.cc.
#include "coordinator/port_lock.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/util/check.h"
#include "tests/coordinator/test_support.h"

namespace cher::coordinator {
namespace {

using testing::TempDir;

// takes a lock in a child process and reports its port through a pipe; the child holds it until
// `release_fd` is readable (closed by the parent)
struct LockHolder {
  pid_t pid = 0;
  int port = 0;
  int release_fd = -1;
};

LockHolder HoldInChild(int first_port, const std::string& dir) {
  int report[2];
  int release[2];
  EXPECT_EQ(::pipe(report), 0);
  EXPECT_EQ(::pipe(release), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(report[0]);
    ::close(release[1]);
    std::optional<PortLock> lock = PortLock::Acquire(first_port, 10, dir);
    const int port = lock ? lock->port() : -1;
    [[maybe_unused]] ssize_t n = ::write(report[1], &port, sizeof port);
    char c;
    n = ::read(release[0], &c, 1);
    ::_exit(0);
  }
  ::close(report[1]);
  ::close(release[0]);
  LockHolder holder;
  holder.pid = pid;
  EXPECT_EQ(::read(report[0], &holder.port, sizeof holder.port),
            static_cast<ssize_t>(sizeof holder.port));
  ::close(report[0]);
  holder.release_fd = release[1];
  return holder;
}

void Release(LockHolder* holder) {
  ::close(holder->release_fd);
  ::waitpid(holder->pid, nullptr, 0);
}

TEST(PortLockTest, TwoCoordinatorsGetDifferentPorts) {
  TempDir dir;
  const int base = testing::TestBasePort();
  LockHolder other = HoldInChild(base, dir.str());
  EXPECT_EQ(other.port, base);
  std::optional<PortLock> dut = PortLock::Acquire(base, 10, dir.str());
  ASSERT_TRUE(dut.has_value());
  EXPECT_EQ(dut->port(), base + 1);  // the held one is skipped
  Release(&other);
}

TEST(PortLockTest, HeldLocksAreSkippedInOneProcessToo) {
  TempDir dir;
  const int base = testing::TestBasePort();
  std::optional<PortLock> first = PortLock::Acquire(base, 3, dir.str());
  std::optional<PortLock> second = PortLock::Acquire(base, 3, dir.str());
  std::optional<PortLock> third = PortLock::Acquire(base, 3, dir.str());
  ASSERT_TRUE(first && second && third);
  EXPECT_EQ(first->port(), base);
  EXPECT_EQ(second->port(), base + 1);
  EXPECT_EQ(third->port(), base + 2);
  EXPECT_FALSE(PortLock::Acquire(base, 3, dir.str()).has_value());  // range exhausted
}

TEST(PortLockTest, ReleasedWhenTheHolderExitsOrDropsIt) {
  TempDir dir;
  const int base = testing::TestBasePort();
  LockHolder other = HoldInChild(base, dir.str());
  ASSERT_EQ(other.port, base);
  Release(&other);  // the process exits: the kernel drops its lock
  std::optional<PortLock> dut = PortLock::Acquire(base, 10, dir.str());
  ASSERT_TRUE(dut.has_value());
  EXPECT_EQ(dut->port(), base);
  dut.reset();
  EXPECT_EQ(PortLock::Acquire(base, 10, dir.str())->port(), base);
}

TEST(PortLockTest, RewritesTheUrlPortOnly) {
  const std::string url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608";
  EXPECT_EQ(UrlPort(url), 7667);
  EXPECT_EQ(UrlWithPort(url, 7701), "udpm://239.255.76.67:7701?ttl=0&recv_buf_size=8388608");
  EXPECT_EQ(UrlWithPort("udpm://239.255.76.67:7667", 8000), "udpm://239.255.76.67:8000");
  EXPECT_THROW(UrlPort("memq://"), Error);
  EXPECT_THROW(UrlPort("udpm://239.255.76.67:x?ttl=0"), Error);
}

}  // namespace
}  // namespace cher::coordinator
