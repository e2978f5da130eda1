# A real circuit from the F1TENTH racetracks (car scale, GPL-3.0), downloaded on first use and
# cached; see docs/tracks.md. The list: `mdopt racecar-tracks`.
catalogue: f1tenth
name: Spielberg          # a catalogue name: Austin, ..., Spielberg, ..., Zandvoort (case and spaces ignored)
path: null               # not used with a catalogue track
scale: 1.0               # multiplies x, y and widths; the F1TENTH files are already at car scale
sha256: null             # expected SHA-256 of the centerline; null: the catalogue's pinned one (set it for a mirror)
raceline: null           # f1tenth: also fetch this track's catalogue race line, for the race-line initialisation
