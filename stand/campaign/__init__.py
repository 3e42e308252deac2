"""`stand campaign`: many stand runs on a distributed engine (Dask): the file format (`spec`), a run as a
task (`task`), the engine and its journal (`engine`), the results (`results`), the command line (`cli`)."""
