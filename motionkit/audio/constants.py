"""Audio constants shared by the music beats and the audio features."""

#: librosa's default hop length (samples).  Audio is analysed at ``fps * HOP_LENGTH``
#: Hz so that one onset / feature frame is one motion frame (the references' choice).
HOP_LENGTH = 512
