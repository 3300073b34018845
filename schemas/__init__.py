"""The wire contract: keys, message types, msgpack codec, validation, array specs. Imports nothing else of ours."""
