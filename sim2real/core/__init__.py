"""Types every layer shares: poses, scans, errors."""
