// Joint groups as the player shows them.

export const GROUPS = ['legs', 'torso', 'arms'];
export const GROUP_COLORS = { legs: '#2f7fd8', torso: '#29a36a', arms: '#e4572e' };
export const DEG = Math.PI / 180;
