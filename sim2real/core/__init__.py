"""What every layer shares: poses, scans, errors, value checks, the CPU clock."""
