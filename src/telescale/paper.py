"""The paper's numbers: Tables 2 (750 ms) and 3 (0 ms) of Richter, Orosco and Yip (ICRA 2019).

One small module that the study (:mod:`telescale.study`) and the calibration
(:mod:`telescale.calibrate`) both read, so neither imports the other for them.
"""

__all__ = ["PAPER", "PAPER_P", "PAPER_PEOPLE"]

#: The study's participants (17 people, each in every cell).
PAPER_PEOPLE = 17

# The paper's Tables 2 (750 ms) and 3 (0 ms): mean, std of weighted error and time (s).
PAPER = {
    750.0: {
        "c=0.3": {"error": (16.4, 13.3), "time": (106.0, 32.0)},
        "c=0.2": {"error": (13.2, 8.22), "time": (92.5, 31.8)},
        "c=0.1": {"error": (9.29, 9.62), "time": (131.0, 42.8)},
        "positional": {"error": (12.3, 14.6), "time": (116.0, 38.0)},
        "velocity": {"error": (9.31, 8.46), "time": (113.0, 35.1)},
    },
    0.0: {
        "c=0.3": {"error": (6.00, 5.60), "time": (40.3, 13.7)},
        "c=0.2": {"error": (4.47, 3.40), "time": (44.3, 17.6)},
        "c=0.1": {"error": (5.35, 5.73), "time": (72.7, 27.9)},
        "positional": {"error": (6.12, 5.01), "time": (60.0, 20.5)},
        "velocity": {"error": (4.76, 4.49), "time": (53.2, 24.5)},
    },
}
PAPER_P = {  # p-values vs c = 0.3 and vs c = 0.2 (error, time)
    750.0: {
        "c=0.3": {"error": (None, 0.305), "time": (None, 0.224)},
        "c=0.2": {"error": (0.305, None), "time": (0.224, None)},
        "c=0.1": {"error": (0.0149, 0.0480), "time": (0.000316, 0.0001)},
        "positional": {"error": (0.0245, 0.572), "time": (0.173, 0.0474)},
        "velocity": {"error": (0.00926, 0.00114), "time": (0.284, 0.00617)},
    },
    0.0: {
        "c=0.3": {"error": (None, 0.266), "time": (None, 0.320)},
        "c=0.2": {"error": (0.266, None), "time": (0.320, None)},
        "c=0.1": {"error": (0.686, 0.486), "time": (0.0001, 0.0001)},
        "positional": {"error": (0.833, 0.243), "time": (0.000246, 0.000100)},
        "velocity": {"error": (0.259, 0.784), "time": (0.0123, 0.0965)},
    },
}
