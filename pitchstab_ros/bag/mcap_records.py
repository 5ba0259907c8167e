"""The MCAP record layout (https://mcap.dev/spec): magic, opcodes and the fixed-size parts of
the records, as ``struct`` formats. The one home of these facts for the reader and the writer.
"""

from __future__ import annotations

import struct

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

RECORD = struct.Struct("<BQ")  # every record: opcode, body length
MESSAGE_HEAD = struct.Struct("<HIQQ")  # a message body: channel id, sequence, log, publish time
MESSAGE_RECORD = struct.Struct("<BQHIQQ")  # RECORD + MESSAGE_HEAD, packed at once by the writer
CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
CHUNK_TIMES = struct.Struct("<QQ")  # the first two fields of a chunk body (and a chunk index)
FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, crc
U16 = struct.Struct("<H")
U32 = struct.Struct("<I")
U64 = struct.Struct("<Q")

TIME_MAX = 2**64 - 1  # the latest log time a record can hold, ns
MAX_RECORD = 4 * 2**30  # a longer record is damage (the reader does not frame past it)
