# module raymarch
