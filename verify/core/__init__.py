"""The toolkit's floor: errors, named tolerances, BLAS threads, progress bars."""
