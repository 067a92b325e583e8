# Small example programs using the library.
