"""MCAP logs: format constants and schemas, the writer, the reader (the reader imports no
MuJoCo)."""
