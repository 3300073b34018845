"""The wire contract: keys, message types, msgpack codec, validation, array specs, a world's scene. Imports nothing else of ours."""
