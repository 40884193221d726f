#pragma once
// The authors' Ant Four Rooms grid, for the fidelity tests of the layout and of the compiled model.

namespace cher::envs::authors {

// The start cell, written `r` in the source as here.
inline constexpr int r = -1;

// h-baselines' `construct_maze('FourRooms')` (hbaselines/envs/efficient_hrl/maze_env_utils.py),
// its rows copied value for value at bbfdf6d, the first commit with the dynamic λ that the paper's
// Four Rooms figure plots (the same rows from 868e98f, 2020-09-24, to HEAD 5c5522b; the one-cell
// doorways of 18e41db, 2020-01-15, were replaced at 868e98f). 1 is a wall, 0 free.
// the rows as the source has them, one per line
// clang-format off
inline constexpr int kFourRooms[13][13] = {
    {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1},
    {1, r, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1},
    {1, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 1, 1},
    {1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1},
    {1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1},
    {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1},
};
// clang-format on

}  // namespace cher::envs::authors
