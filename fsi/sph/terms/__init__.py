"""One module per physical term, each a small function of one particle pair
(or one particle) so that `fsi.sph.rates` can fuse them into a single pass."""
