"""rpam's tests, in folders mirroring rpam's subpackages (solving, analysis, fitting, plotting,
teaching, cli); the package-wide ones (public API, layers, bit-for-bit hashes, fuzz) here."""
