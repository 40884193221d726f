#include "common/envs/mujoco/maze_layout.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/util/check.h"

namespace cher::envs {

MazeLayout::MazeLayout(std::vector<std::string> rows, double block_size)
    : rows_(std::move(rows)), block_size_(block_size) {
  CHER_THROW_UNLESS(!rows_.empty(), "maze layout has no rows");
  CHER_THROW_UNLESS(block_size_ > 0.0, "maze block size must be positive, got ", block_size_);
  int starts = 0;
  for (int i = 0; i < static_cast<int>(rows_.size()); ++i) {
    CHER_THROW_UNLESS(rows_[i].size() == rows_[0].size(), "maze row ", i, " has ", rows_[i].size(),
                      " cells, expected ", rows_[0].size());
    for (int j = 0; j < static_cast<int>(rows_[i].size()); ++j) {
      const char c = rows_[i][j];
      CHER_THROW_UNLESS(c == '#' || c == '.' || c == 'r', "maze cell (", i, ", ", j, ") is '", c,
                        "', expected '#', '.' or 'r'");
      if (c == 'r') {
        start_row_ = i;
        start_col_ = j;
        ++starts;
      }
    }
  }
  CHER_THROW_UNLESS(starts == 1, "maze layout needs exactly one start cell 'r', got ", starts);
}

MazeLayout MazeLayout::UMaze(double block_size) {
  return MazeLayout({"#####",  //
                     "#r..#",  //
                     "###.#",  //
                     "#...#",  //
                     "#####"},
                    block_size);
}

MazeLayout MazeLayout::FourRooms(double block_size) {
  // h-baselines' FourRooms grid (hbaselines/envs/efficient_hrl/maze_env_utils.py, construct_maze),
  // row i at y = 2·(i − 1), column j at x = 2·(j − 1): its doorways are not symmetric
  return MazeLayout({"#############",  //
                     "#r....#.....#",  //
                     "#...........#",  //
                     "#...........#",  //
                     "#.....#.....#",  //
                     "#.....#.....#",  //
                     "##..###.....#",  //
                     "#.....###..##",  //
                     "#.....#.....#",  //
                     "#...........#",  //
                     "#...........#",  //
                     "#.....#.....#",  //
                     "#############"},
                    block_size);
}

bool MazeLayout::IsWall(int row, int col) const {
  if (row < 0 || row >= static_cast<int>(rows_.size())) return true;
  if (col < 0 || col >= static_cast<int>(rows_[row].size())) return true;
  return rows_[row][col] == '#';
}

std::vector<WallBox> MazeLayout::WallBoxes() const {
  const int n_rows = static_cast<int>(rows_.size());
  const int n_cols = static_cast<int>(rows_[0].size());
  std::vector<std::vector<bool>> covered(n_rows, std::vector<bool>(n_cols, false));
  std::vector<WallBox> boxes;
  const double h = 0.5 * block_size_;
  // horizontal runs of two or more wall cells
  for (int i = 0; i < n_rows; ++i) {
    for (int j = 0; j < n_cols;) {
      int end = j;
      while (end < n_cols && IsWall(i, end)) ++end;
      if (end - j >= 2) {
        boxes.push_back({0.5 * (CellX(j) + CellX(end - 1)), CellY(i), (end - j) * h, h});
        for (int k = j; k < end; ++k) covered[i][k] = true;
      }
      j = std::max(end, j + 1);
    }
  }
  // the single cells left, merged down columns
  for (int j = 0; j < n_cols; ++j) {
    for (int i = 0; i < n_rows;) {
      int end = i;
      while (end < n_rows && IsWall(end, j) && !covered[end][j]) ++end;
      if (end > i) boxes.push_back({CellX(j), 0.5 * (CellY(i) + CellY(end - 1)), h, (end - i) * h});
      i = std::max(end, i + 1);
    }
  }
  return boxes;
}

double MazeLayout::Diagonal() const {
  return block_size_ *
         std::hypot(static_cast<double>(rows_.size()), static_cast<double>(rows_[0].size()));
}

bool MazeLayout::DiscIsFree(double x, double y, double radius) const {
  for (const WallBox& box : WallBoxes()) {
    const double dx = std::max(std::abs(x - box.x) - box.half_x, 0.0);
    const double dy = std::max(std::abs(y - box.y) - box.half_y, 0.0);
    if (dx * dx + dy * dy < radius * radius) return false;
  }
  return true;
}

}  // namespace cher::envs
