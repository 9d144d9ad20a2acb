"""Vision: colour segmentation and target localisation (kornia), Gabor filter banks."""
