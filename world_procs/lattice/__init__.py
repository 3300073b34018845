"""The paper's lattice worlds: a point on a grid of cells, seen one-hot or through a retina.

One module per task (grid1d, grid1d_ms, grid1d_noise, grid2d, grid2d_dc, image1d, image2d), each
with its datasheet; `base` holds what they share (`LatticeWorld`, `LatticePreprocess`,
`LatticeReward`, the oracle, `lattice_task`) and `retina` the image worlds' field of view.
"""
