"""The parts of `.ci/check_mcap.py` (the entry point, whose docstring says what is checked):

- check.py: the check of one file (framing and CRCs first, summary, channels, every message);
- crc.py: the walk over the top-level records and every CRC the file carries (zlib);
- descriptors.py: the official .proto files (a small parser) and the comparison of an embedded
  FileDescriptorSet with them;
- decode.py: protobuf messages decoded with their descriptor and turned into their JSON shape;
- foxglove.py: the official JSON schemas, the FrameTransforms checks and the frame tree;
- selftest.py: --self-test, broken variants of a good file that must be caught.

The modules import PyPI `mcap`; check_mcap.py reports when it is missing.
"""
