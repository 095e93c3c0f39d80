# Breakfast Actions: sandwich
name: sandwich
ingredients: [bun, butter, topping]
utensils: [knife]
substitutes: [plate]
average_time: 120
