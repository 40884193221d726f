#pragma once
/// @file
/// Maze layouts drawn on a grid of square blocks, as the environments build their walls from.

#include <array>
#include <string>
#include <vector>

namespace cher::envs {

/// An axis-aligned wall box in the horizontal plane (centre and half sizes, world units).
struct WallBox {
  double x = 0.0;       ///< centre x
  double y = 0.0;       ///< centre y
  double half_x = 0.0;  ///< half size along x
  double half_y = 0.0;  ///< half size along y
  /// The colour it is drawn in: grey, unless a task paints its walls (Visual Ant Maze does).
  std::array<double, 4> rgba = {0.4, 0.4, 0.5, 1.0};
};

/// A maze on a grid: '#' is a wall block, '.' free, 'r' the free start cell, which sits at the
/// world origin. Row i, column j has its centre at ((j − start column)·s, (i − start row)·s) for
/// block size s, so +x runs along a row and +y down the rows.
class MazeLayout {
 public:
  /// A layout from its rows. @throws cher::Error for ragged rows, unknown characters or not
  /// exactly one start cell.
  MazeLayout(std::vector<std::string> rows, double block_size);

  /// The U-shaped corridor of Ant Maze: start (0,0), the bend at (2s, s), the far end at (0, 2s).
  static MazeLayout UMaze(double block_size);

  /// Four rooms in an 11×11-cell interior, joined by two-cell doorways; start at one corner
  /// (0,0), the other corners at (0, 10s), (10s, 0), (10s, 10s).
  static MazeLayout FourRooms(double block_size);

  /// Grid rows, top (row 0) first.
  const std::vector<std::string>& rows() const { return rows_; }

  /// Side of one block, world units.
  double block_size() const { return block_size_; }

  /// Whether cell (row, col) is a wall; cells outside the grid count as walls.
  bool IsWall(int row, int col) const;

  /// World x of column `col`'s centre.
  double CellX(int col) const { return (col - start_col_) * block_size_; }

  /// World y of row `row`'s centre.
  double CellY(int row) const { return (row - start_row_) * block_size_; }

  /// The walls as few boxes: runs of wall cells along rows, and the cells left over merged down
  /// columns.
  std::vector<WallBox> WallBoxes() const;

  /// The grid's diagonal, world units: no two points of the maze are farther apart, so no
  /// distance-to-target reward on it is larger.
  double Diagonal() const;

  /// Whether a disc of `radius` centred at (x, y) overlaps no wall block.
  bool DiscIsFree(double x, double y, double radius) const;

 private:
  std::vector<std::string> rows_;
  double block_size_ = 1.0;
  int start_row_ = 0;
  int start_col_ = 0;
};

}  // namespace cher::envs
