"""jcd: JCD (joint rolling-shutter correction and deblurring) in pure PyTorch."""
__version__ = "0.1.0"
