"""drake-cable-arm: a cable-driven manipulator and its TDE sliding-mode controllers in Drake."""
