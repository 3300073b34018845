"""The paper's lattice worlds (grid1d, grid1d_ms, grid1d_noise, grid1d_cont, grid2d, grid2d_dc, grid2d_cont, image1d, image2d), their shared `base` and the image worlds' `retina`."""
