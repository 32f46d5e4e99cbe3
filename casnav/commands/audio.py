"""``casnav audio devices | test | render``: audio devices, a live sweep test, offline sonification."""

from __future__ import annotations

import sys
import time

from casnav.errors import CasnavError, DeviceError


def register(sub) -> None:
    p = sub.add_parser("audio", help="audio output: list devices, play a test sweep, render detections to WAV")
    asub = p.add_subparsers(dest="audio_cmd", metavar="ACTION")

    d = asub.add_parser("devices", help="list audio output devices (same as --list-audio-devices)")
    d.set_defaults(func=cmd_devices)

    t = asub.add_parser("test", help="play a cue sweeping left -> right (calm, then urgent) on a device")
    t.add_argument("--device", default=None, help="output device name or index (default: system default)")
    t.add_argument("--seconds", type=float, default=4.0, help="length of the sweep, s (default 4)")
    t.add_argument("--record", metavar="WAV", default=None, help="also save what was played to this WAV")
    t.add_argument("--wav", metavar="WAV", default=None,
                   help="render the sweep to this WAV offline instead of playing it (no device needed)")
    t.add_argument("--config", default=None, help="TOML config ([sound] table)")
    t.set_defaults(func=cmd_test, kernels=True)

    r = asub.add_parser("render", help="sonify a detections.jsonl offline into a 2-channel WAV")
    r.add_argument("detections", metavar="DETECTIONS.jsonl")
    r.add_argument("--calib", required=True, help="calib.yaml of the clip the detections came from")
    r.add_argument("--out", required=True, metavar="WAV", help="output WAV (16-bit, left = left ear)")
    r.add_argument("--duration", type=float, default=None,
                   help="length, s (default: span of the detections + one frame interval)")
    r.add_argument("--t0", type=float, default=None, help="the clip's first timestamp, s (default: first line)")
    r.add_argument("--no-latency", action="store_true",
                   help="start each cue at its frame time instead of frame time + latency_ms")
    r.add_argument("--config", default=None, help="TOML config ([sound] table)")
    r.set_defaults(func=cmd_render, kernels=True)

    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def sound_params(config_path):
    """SoundParams from a TOML config's [sound] table (defaults without one)."""
    from casnav.sound.params import SoundParams

    if not config_path:
        return SoundParams()
    from casnav.config import load_config

    return load_config(config_path).sound


def cmd_devices(args) -> int:
    from casnav.sound.live import format_devices, list_output_devices

    print(format_devices(list_output_devices()))
    return 0


def cmd_test(args) -> int:
    from casnav.sound.live import LiveAudio
    from casnav.sound.offline import OfflineSonifier, write_wav
    from casnav.sound.scene import SoundScene
    from casnav.sound.sweep import sweep_scenes

    if args.seconds <= 0:
        raise CasnavError(f"--seconds must be positive, got {args.seconds}")
    params = sound_params(args.config)
    scenes = sweep_scenes(args.seconds, params)
    if args.wav:
        off = OfflineSonifier(params)
        for t_s, scene in scenes:
            off.push(t_s, scene)
        off.write_wav(args.wav, args.seconds)
        print(f"wrote {args.wav} ({args.seconds:.1f} s, {off.sample_rate} Hz)", file=sys.stderr)
        return 0
    audio = LiveAudio(params, device=args.device, record_s=args.seconds + 1.0 if args.record else 0.0)
    audio.start()
    if not audio.available:
        raise DeviceError(f"{audio.reason}")
    print(f"playing a {args.seconds:.1f} s sweep left -> right on {audio.device_name} "
          f"({audio.sample_rate} Hz, blocksize {audio.blocksize}, reported output latency "
          f"{1000 * audio.output_latency_s:.1f} ms)", file=sys.stderr)
    t0 = time.monotonic()
    try:
        for t_s, scene in scenes:
            time.sleep(max(0.0, t0 + t_s - time.monotonic()))
            audio.submit(scene)
        time.sleep(max(0.0, t0 + args.seconds - time.monotonic()))
        audio.submit(SoundScene(args.seconds))  # silence
        time.sleep(0.1)
    finally:
        elapsed = time.monotonic() - t0
        audio.stop()
    expected = elapsed * audio.sample_rate / audio.blocksize
    print(f"{audio.callbacks} audio callbacks in {elapsed:.2f} s (expected {expected:.0f}), "
          f"{audio.underflows} underflows, measured DAC latency {1000 * audio.last_dac_latency_s:.1f} ms",
          file=sys.stderr)
    if args.record:
        write_wav(args.record, audio.recorded(), audio.sample_rate)
        print(f"wrote {args.record}", file=sys.stderr)
    return 0


def cmd_render(args) -> int:
    from casnav.rig import Rig
    from casnav.sound.offline import sonify_detections

    params = sound_params(args.config)
    rig = Rig.load(args.calib)
    off, duration_s = sonify_detections(args.detections, rig, params, t0_s=args.t0, duration_s=args.duration,
                                        add_latency=not args.no_latency)
    if duration_s <= 0:
        raise CasnavError(f"{args.detections}: nothing to render (duration {duration_s:.3f} s); pass --duration")
    off.write_wav(args.out, duration_s)
    print(f"wrote {args.out}: {duration_s:.2f} s, {off.sample_rate} Hz, 2-channel 16-bit", file=sys.stderr)
    return 0
