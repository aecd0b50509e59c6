site_name: tfs-kin
site_description: Planning and checking how the Tracking Fluoroscope System follows a person
docs_dir: docs
strict: true
nav:
  - Overview: index.md
  - Installation: installation.md
  - Conventions: conventions.md
  - Robot models: robots.md
  - Wheels (ICR): wheels.md
  - Human motion: motion.md
  - Linear dynamics: dynamics.md
  - Trajectories: trajectories.md
  - Whole-body QP: wholebody.md
  - PA-10 pitch study: pa10.md
  - Follow study: follow.md
  - Follow envelope: envelope.md
  - Safety: safety.md
  - Results schema: results.md
