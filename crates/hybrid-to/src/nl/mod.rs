//! Reading AMPL `.nl` files and writing `.sol` files.
