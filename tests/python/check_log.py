"""Reads a shearcell log with the official MCAP Python reader and decodes every message
through the schemas embedded in the file (mcap-protobuf-support). Prints one JSON summary.

Usage: python check_log.py LOG [--cut]    (--cut: the file may lack its footer/summary)
Exit 0 when every message decoded; 1 otherwise.
"""
import json
import sys

from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory


def main() -> int:
    path = sys.argv[1]
    cut = "--cut" in sys.argv[2:]
    counts = {}
    fields = {}
    with open(path, "rb") as f:
        if cut:
            reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
            it = reader.iter_decoded_messages(log_time_order=False)
        else:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            it = reader.iter_decoded_messages()
        try:
            for schema, channel, message, decoded in it:
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic not in fields:
                    fields[channel.topic] = {
                        "schema": schema.name,
                        "encoding": schema.encoding,
                        "fields": sorted(fd.name for fd, _ in decoded.ListFields()),
                    }
                if channel.topic == "/particles" and len(decoded.position_m) != 3 * len(decoded.id):
                    print(json.dumps({"error": "position_m length mismatch"}))
                    return 1
        except Exception as e:  # a cut file ends in an error after its last complete chunk
            if not cut:
                raise
            fields["_end"] = type(e).__name__
    print(json.dumps({"counts": counts, "topics": fields}, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
