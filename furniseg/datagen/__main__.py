import sys

from furniseg.datagen import main

sys.exit(main())
