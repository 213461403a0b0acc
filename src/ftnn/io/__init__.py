"""File formats and safe writing: atomic writes and memory checks (:mod:`.files`) and the
validated reading of a saved run (:mod:`.result_file`).

Owns: bytes on disk. May import: errors and validation only, so every stage can write files.
"""
