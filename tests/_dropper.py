"""A file arriving in a Panel FileDropper, as Panel delivers it: the widget's value dict is
changed in place, then its event is triggered (so the same name again is an event too)."""


def drop(dropper, files):
    dropper.value.clear()
    dropper.value.update(files)
    dropper.param.trigger("value")
