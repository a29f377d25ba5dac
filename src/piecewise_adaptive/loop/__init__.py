"""Your own real-time loop: ``RealtimeController`` and what a step checks, counts and updates."""
