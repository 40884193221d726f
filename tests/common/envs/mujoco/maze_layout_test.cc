// Tests common/envs/mujoco/maze_layout.cc: cell coordinates, wall boxes, layout checks.
#include "common/envs/mujoco/maze_layout.h"

#include <utility>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "tests/common/envs/mujoco/authors_four_rooms.h"

namespace cher::envs {
namespace {

// Whether the point (x, y) lies inside any box.
bool InsideBox(const std::vector<WallBox>& boxes, double x, double y) {
  for (const WallBox& b : boxes) {
    if (std::abs(x - b.x) < b.half_x && std::abs(y - b.y) < b.half_y) return true;
  }
  return false;
}

TEST(MazeLayoutTest, UMazeCellsSitWhereThePaperPutsThem) {
  const MazeLayout dut = MazeLayout::UMaze(8.0);
  // start (0,0); the evaluation targets (16,0), (16,16), (0,16) are free cells
  EXPECT_DOUBLE_EQ(dut.CellX(1), 0.0);
  EXPECT_DOUBLE_EQ(dut.CellY(1), 0.0);
  EXPECT_DOUBLE_EQ(dut.CellX(3), 16.0);
  EXPECT_DOUBLE_EQ(dut.CellY(3), 16.0);
  EXPECT_FALSE(dut.IsWall(1, 3));
  EXPECT_FALSE(dut.IsWall(3, 3));
  EXPECT_FALSE(dut.IsWall(3, 1));
  EXPECT_TRUE(dut.IsWall(2, 1));
  EXPECT_TRUE(dut.IsWall(-1, 0));
}

TEST(MazeLayoutTest, WallBoxesCoverExactlyTheWallCells) {
  for (const MazeLayout& dut : {MazeLayout::UMaze(8.0), MazeLayout::FourRooms(2.0)}) {
    const auto boxes = dut.WallBoxes();
    EXPECT_LT(boxes.size(), 30u) << "walls should be merged into few boxes";
    for (int i = 0; i < static_cast<int>(dut.rows().size()); ++i) {
      for (int j = 0; j < static_cast<int>(dut.rows()[i].size()); ++j) {
        EXPECT_EQ(InsideBox(boxes, dut.CellX(j), dut.CellY(i)), dut.IsWall(i, j))
            << "cell " << i << ", " << j;
      }
    }
  }
}

TEST(MazeLayoutTest, FourRoomsIsTheAuthorsGridCellByCell) {
  // against the authors' integer rows themselves (authors_four_rooms.h), start cell included
  const MazeLayout dut = MazeLayout::FourRooms(2.0);
  ASSERT_EQ(dut.rows().size(), 13u);
  for (int i = 0; i < 13; ++i) {
    ASSERT_EQ(dut.rows()[i].size(), 13u);
    for (int j = 0; j < 13; ++j) {
      const int cell = authors::kFourRooms[i][j];
      EXPECT_EQ(dut.IsWall(i, j), cell == 1) << "cell " << i << ", " << j;
      EXPECT_EQ(dut.rows()[i][j] == 'r', cell == authors::r) << "cell " << i << ", " << j;
    }
  }
  EXPECT_TRUE(dut.IsWall(13, 0));  // outside the grid
  EXPECT_DOUBLE_EQ(dut.CellX(1), 0.0);
  EXPECT_DOUBLE_EQ(dut.CellY(1), 0.0);
  EXPECT_DOUBLE_EQ(dut.CellX(11), 20.0);
  EXPECT_DOUBLE_EQ(dut.CellY(11), 20.0);
  // the evaluation corners are free
  for (const auto& [x, y] : {std::pair{0.0, 20.0}, {20.0, 0.0}, {20.0, 20.0}}) {
    EXPECT_TRUE(dut.DiscIsFree(x, y, 0.9)) << x << ", " << y;
  }
}

TEST(MazeLayoutTest, BadLayoutsAreErrors) {
  EXPECT_THROW(MazeLayout({"###", "#.#", "###"}, 1.0), Error);  // no start
  EXPECT_THROW(MazeLayout({"###", "#rr", "###"}, 1.0), Error);  // two starts
  EXPECT_THROW(MazeLayout({"###", "#r", "###"}, 1.0), Error);   // ragged
  EXPECT_THROW(MazeLayout({"###", "#rx", "###"}, 1.0), Error);  // unknown cell
  EXPECT_THROW(MazeLayout({"###", "#r#", "###"}, 0.0), Error);  // block size
}

}  // namespace
}  // namespace cher::envs
