# A real circuit from the TUM racetrack-database (full scale, LGPL-3.0), downloaded on first use
# and cached; see docs/tracks.md. The list: `mdopt racecar-tracks`.
catalogue: tum
name: Spielberg          # a catalogue name: Austin, ..., Spielberg, Suzuka, ..., Zandvoort (case and spaces ignored)
path: null               # not used with a catalogue track
scale: 0.125             # 1/8: real widths of 10-12 m become 1.3-1.5 m (at 1/12.6, the F1TENTH files' length
                         # scale, they would be under 1 m: too narrow for the car); docs/tracks.md
sha256: null             # expected SHA-256 of the centerline; null: the catalogue's pinned one (set it for a mirror)
