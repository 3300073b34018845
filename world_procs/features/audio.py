"""audio_features: binned FFT frames of real speech audio, for the feature creator.

Not a reward task: there is no action and no reward. The speech is synthesised at run time
by Debian's `espeak-ng` (a formant synthesiser: real speech sounds, no recording shipped, no
download), reading Aesop's "The North Wind and the Sun" in several English voices. Each
step is one frame of the sound, in order, so consecutive frames carry the slow changes of
phonemes, and features of later frames can group with those of earlier ones into higher levels;
at the end of the audio the stream starts again. `launch.bench.features` feeds it to the BECCA
agent's feature creator and draws the learned features per level back in spectral space.

Frame (one step): `FRAME_SAMPLES` samples (Hann window) every `HOP_SAMPLES`; power spectrum by
FFT; summed into `N_BANDS` bands spaced evenly on the mel scale from `LOW_HZ` to `HIGH_HZ`;
level in dB; then gain control, as a cochlea's: each frame's levels are mapped to [0, 1] over
the `FRAME_RANGE_DB` below that frame's loudest band (quieter is 0), so the sensors say which
bands carry the sound, not how loud it is; a frame whose loudest band is more than
`SILENCE_DB` below the recording's loudest is silence, all zeros (it makes no features).

| sensor    | meaning                                                    | range  |
|-----------|------------------------------------------------------------|--------|
| band_i    | loudness of mel band i, i = 0..N_BANDS-1, low to high      | [0, 1] |

Projection to spectral space (`band_centres`): a vector over the sensors is a weight per
band, drawn against the bands' centre frequencies.

Version history: v1, first version.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import wave
from pathlib import Path

import numpy as np

from schemas.errors import BeccaError

__all__ = [
    "TEXT",
    "VOICES",
    "N_BANDS",
    "EspeakMissing",
    "speech",
    "spectral_frames",
    "band_centres",
    "FrameStream",
]

TEXT = (
    "The North Wind and the Sun were disputing which was the stronger, when a traveler came "
    "along wrapped in a warm cloak. They agreed that the one who first succeeded in making the "
    "traveler take his cloak off should be considered stronger than the other. Then the North "
    "Wind blew as hard as he could, but the more he blew the more closely did the traveler "
    "fold his cloak around him; and at last the North Wind gave up the attempt. Then the Sun "
    "shined out warmly, and immediately the traveler took off his cloak. And so the North Wind "
    "was obliged to confess that the Sun was the stronger of the two."
)
"""Aesop's fable, the phonetics' standard passage (public domain): every English phoneme."""
VOICES = ("en-us", "en-gb", "en-gb-scotland")
"""espeak-ng voices reading the text in turn: three accents, so features are not one voice's."""
WORDS_PER_MINUTE = 150
"""Speaking rate (espeak-ng's -s): an ordinary conversational pace."""
FRAME_SAMPLES = 512
"""FFT length: 23 ms at espeak-ng's 22,050 Hz, short enough that a phoneme spans frames."""
HOP_SAMPLES = 256
"""Step between frames: half a frame (11.6 ms)."""
N_BANDS = 32
"""Mel bands: about the resolution of a cochlear filterbank model at this bandwidth."""
LOW_HZ = 100.0
"""Lowest band edge: below the voices' fundamental frequency there is nothing of speech."""
HIGH_HZ = 8000.0
"""Highest band edge: fricatives' energy reaches about here; espeak-ng's Nyquist is 11 kHz."""
FRAME_RANGE_DB = 20.0
"""Levels this far below a frame's loudest band map to 0: the formants stand out, the rest
is 0, so the bands of one sound are co-active enough to group (a wider range leaves every band
weakly on and no pair groups)."""
SILENCE_DB = 50.0
"""Frames whose loudest band is this far below the recording's loudest are silence."""


class EspeakMissing(BeccaError, FileNotFoundError):
    """The `espeak-ng` program, which synthesises the speech, is not installed."""


def _espeak() -> str:
    path = shutil.which("espeak-ng")
    if path is None:
        raise EspeakMissing(
            "audio_features needs the espeak-ng speech synthesiser, which is not on PATH; "
            "install it with `apt-get install -y espeak-ng` (Debian/Ubuntu package espeak-ng)"
        )
    return path


def speech(voices: tuple[str, ...] = VOICES, text: str = TEXT) -> tuple[np.ndarray, int]:
    """Synthesises `text` in each voice and returns (samples in [-1, 1], sample rate).

    Raises:
        EspeakMissing: When espeak-ng is not installed.
        RuntimeError: When espeak-ng fails.
    """
    exe = _espeak()
    parts, rate = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for voice in voices:
            out = Path(tmp) / f"{voice}.wav"
            r = subprocess.run(
                [exe, "-v", voice, "-s", str(WORDS_PER_MINUTE), "-w", str(out), text],
                capture_output=True,
                text=True,
                timeout=60,
            )
            if r.returncode != 0 or not out.is_file():
                raise RuntimeError(
                    f"espeak-ng failed for voice {voice!r} (exit {r.returncode}): {r.stderr.strip()}"
                )
            with wave.open(str(out)) as w:
                if w.getsampwidth() != 2 or w.getnchannels() != 1:
                    raise RuntimeError(
                        f"espeak-ng wrote {w.getnchannels()} channel(s) of "
                        f"{8 * w.getsampwidth()} bits; expected mono 16-bit"
                    )
                rate = w.getframerate()
                parts.append(np.frombuffer(w.readframes(w.getnframes()), dtype="<i2") / 32768.0)
    return np.concatenate(parts), rate


def _mel(hz: np.ndarray) -> np.ndarray:
    return 2595.0 * np.log10(1.0 + hz / 700.0)


def _hz(mel: np.ndarray) -> np.ndarray:
    return 700.0 * (10.0 ** (mel / 2595.0) - 1.0)


def _band_edges() -> np.ndarray:
    return _hz(np.linspace(_mel(np.array(LOW_HZ)), _mel(np.array(HIGH_HZ)), N_BANDS + 1))


def band_centres() -> np.ndarray:
    """Centre frequency of each band, in Hz (the sensors' spectral positions)."""
    edges = _band_edges()
    return np.sqrt(edges[:-1] * edges[1:])


def spectral_frames(samples: np.ndarray, rate: int) -> np.ndarray:
    """The sensor vectors of every frame of `samples`: shape (frames, N_BANDS), in [0, 1]."""
    n = 1 + (len(samples) - FRAME_SAMPLES) // HOP_SAMPLES
    if n < 1:
        raise ValueError(f"spectral_frames: {len(samples)} samples, need >= {FRAME_SAMPLES}")
    idx = np.arange(FRAME_SAMPLES)[None, :] + HOP_SAMPLES * np.arange(n)[:, None]
    power = np.abs(np.fft.rfft(samples[idx] * np.hanning(FRAME_SAMPLES), axis=1)) ** 2
    freqs = np.fft.rfftfreq(FRAME_SAMPLES, 1.0 / rate)
    band = np.digitize(freqs, _band_edges()) - 1  # -1 or N_BANDS: outside every band
    inside = (band >= 0) & (band < N_BANDS)
    bands = np.zeros((n, N_BANDS))
    np.add.at(bands.T, band[inside], power[:, inside].T)
    db = 10.0 * np.log10(bands + 1e-12)
    loudest = db.max(axis=1, keepdims=True)
    out = np.clip((db - (loudest - FRAME_RANGE_DB)) / FRAME_RANGE_DB, 0.0, 1.0)
    out[loudest[:, 0] < db.max() - SILENCE_DB] = 0.0
    return out


class FrameStream:
    """An endless stream of the speech's spectral frames, in order, looping at the end."""

    sensor_names = tuple(f"band_{i}" for i in range(N_BANDS))
    n_sensors = N_BANDS

    def __init__(self, frames: np.ndarray | None = None) -> None:
        """Synthesises the speech (unless `frames` are given) and starts at its first frame."""
        if frames is None:
            frames = spectral_frames(*speech())
        self.frames = frames
        self._k = 0

    def next(self) -> np.ndarray:
        """The next frame's `N_BANDS` sensors."""
        out = self.frames[self._k % len(self.frames)]
        self._k += 1
        return out
