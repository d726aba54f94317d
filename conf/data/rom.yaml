# Synthetic range of motion: every joint through its anatomical range (T-pose, arms overhead,
# squat, trunk flexion with twist, head turns, lying prone), known joint trajectory. Keys and
# defaults: DataConf in mdcwarp/experiment/config.py (period is not used; duration [s] is the
# whole sequence of poses, mdcwarp.fit.synthetic.ROM_POSES).
kind: rom
duration: 26.0
